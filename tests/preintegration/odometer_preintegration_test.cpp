#include "fusemap/preintegration/odometer_preintegration.h"

#include <gtest/gtest.h>

#include <cmath>
#include <iostream>
#include <random>

#include "fusemap/core/error.h"
#include "fusemap/core/so3.h"
#include "test_support.h"
#include "vehicle_sim.h"

namespace fusemap {
namespace {

using Eigen::Matrix3d;
using Eigen::Vector3d;
using test::NumericJacobian;
using test::RelMaxError;
using test::VehicleSim;

// A wheel frame that is neither aligned with nor centred on the IMU.
SE3 OffsetWheelFrame() {
  const Eigen::Quaterniond q(Eigen::AngleAxisd(0.3, Vector3d(0.2, -0.5, 1.0).normalized()));
  return SE3(q, Vector3d(0.4, -0.25, 0.6));
}

struct ScenarioCase {
  const char* name;
  test::Path path;
  SE3 T_b_o;
  double t0, t1;
};

// Noise-free drives: the pre-integrated (alpha, dR) equal the true relative motion of b.
TEST(OdometerScenario, ReproducesTheTrueRelativeMotion) {
  const std::vector<ScenarioCase> cases = {
      {"straight", test::StraightPath(2.0), SE3::Identity(), 0.0, 5.0},
      {"circle", test::CirclePath(8.0, 3.0), SE3::Identity(), 1.0, 9.0},
      {"slope", test::SlopePath(0.15, 1.0, 0.4), SE3::Identity(), 0.0, 5.0},
      {"circle, offset wheel frame", test::CirclePath(8.0, 3.0), OffsetWheelFrame(), 1.0, 9.0},
      {"figure eight, offset wheel frame", test::FigureEightPath(30, 15, 2, 40), OffsetWheelFrame(),
       3.0, 8.0},
  };
  for (const ScenarioCase& c : cases) {
    const VehicleSim sim(c.path, c.T_b_o);
    const auto pre = OdometerPreintegration::FromSamples(
        sim.Samples(c.t0, c.t1, 200.0), OdometerNoise{}, c.T_b_o, Vector3d::Zero());
    const SE3 T_i = sim.PoseB(c.t0), T_j = sim.PoseB(c.t1);
    const Vector3d alpha_true = T_i.q.conjugate() * (T_j.p - T_i.p);
    const Eigen::Quaterniond dq_true = T_i.q.conjugate() * T_j.q;
    const double pos_err = (pre.alpha() - alpha_true).norm();
    const double rot_err = so3::LogQ(dq_true.conjugate() * pre.delta_q()).norm();
    EXPECT_LT(pos_err, 1e-5 * (1.0 + alpha_true.norm())) << c.name << " pos " << pos_err;
    EXPECT_LT(rot_err, 1e-6) << c.name << " rot " << rot_err;
    EXPECT_NEAR(pre.dt(), c.t1 - c.t0, 1e-9) << c.name;
    // The residual at the true poses is zero up to the same discretisation error.
    EXPECT_LT(pre.Residual(T_i, T_j, Vector3d::Zero(), 1.0).norm(), 1e-5) << c.name;
    EXPECT_GT(pre.distance(), 0.99 * alpha_true.norm()) << c.name;
    std::cout << c.name << ": |d alpha| " << pos_err << " m, |d theta| " << rot_err << " rad\n";
  }
}

// A constant gyro bias and a scale error: removed exactly when the linearisation point is right.
TEST(OdometerScenario, RemovesBiasAndScaleAtTheLinearisationPoint) {
  const SE3 T_b_o = OffsetWheelFrame();
  const VehicleSim sim(test::CirclePath(8.0, 3.0), T_b_o);
  const Vector3d bg(0.001, -0.002, 0.0015);  // within the re-integration threshold
  const double scale = 1.03;                 // the encoder under-reads by 3%
  auto samples = sim.Samples(0.0, 4.0, 200.0);
  for (auto& s : samples) {
    s.gyro += bg;
    s.speed /= scale;
  }
  const auto pre = OdometerPreintegration::FromSamples(samples, OdometerNoise{}, T_b_o, bg, scale);
  const SE3 T_i = sim.PoseB(0.0), T_j = sim.PoseB(4.0);
  EXPECT_LT(pre.Residual(T_i, T_j, bg, scale).norm(), 1e-5);
  // Linearised at zero bias / unit scale, the first-order correction gets close, re-integration
  // gets it exactly.
  auto pre0 =
      OdometerPreintegration::FromSamples(samples, OdometerNoise{}, T_b_o, Vector3d::Zero(), 1.0);
  // First order in bg (and the bg x scale cross term): under 1% of the uncorrected residual.
  const double uncorrected = pre0.Residual(T_i, T_j, Vector3d::Zero(), 1.0).norm();
  EXPECT_GT(uncorrected, 0.3);
  EXPECT_LT(pre0.Residual(T_i, T_j, bg, scale).norm(), 0.01 * uncorrected);
  EXPECT_FALSE(pre0.ReintegrateIfNeeded(bg, scale));
  pre0.Reintegrate(bg, scale);
  EXPECT_LT(pre0.Residual(T_i, T_j, bg, scale).norm(), 1e-5);
  // Past the threshold, ReintegrateIfNeeded does it.
  EXPECT_TRUE(pre0.ReintegrateIfNeeded(bg + Vector3d(0.01, 0, 0), scale));
  EXPECT_EQ(pre0.lin_bg(), bg + Vector3d(0.01, 0, 0));
}

// The propagated bias Jacobians against central differences of re-integration, and the scale
// Jacobian (alpha is affine in the scale, so it is exact).
TEST(OdometerJacobians, BiasAndScaleJacobiansMatchReintegration) {
  const SE3 T_b_o = OffsetWheelFrame();
  const VehicleSim sim(test::FigureEightPath(30, 15, 2, 40), T_b_o);
  const auto samples = sim.Samples(2.0, 4.0, 100.0);
  const Vector3d bg0(0.002, -0.001, 0.003);
  const double s0 = 1.01;
  const auto pre = OdometerPreintegration::FromSamples(samples, OdometerNoise{}, T_b_o, bg0, s0);
  const auto f = [&](const Eigen::VectorXd& d) {
    auto p = OdometerPreintegration::FromSamples(samples, OdometerNoise{}, T_b_o, bg0 + d.head<3>(),
                                                 s0 + d[3]);
    Eigen::VectorXd out(6);
    out << p.alpha() - pre.alpha(), so3::LogQ(pre.delta_q().conjugate() * p.delta_q());
    return out;
  };
  const Eigen::MatrixXd numeric = NumericJacobian(f, 4, 1e-6);
  Eigen::MatrixXd analytic = Eigen::MatrixXd::Zero(6, 4);
  analytic.block<3, 3>(0, 0) = pre.d_alpha_d_bg();
  analytic.block<3, 3>(3, 0) = pre.d_theta_d_bg();
  analytic.block<3, 1>(0, 3) = pre.d_alpha_d_scale();
  // The mid-point step's E = I - [w]x dt is first order in dt, so the propagated bias Jacobians
  // differ from the exact derivative of the discrete integration by O(dt).
  EXPECT_LT(RelMaxError(analytic.leftCols<3>(), numeric.leftCols<3>()), 5e-3)
      << "analytic\n"
      << analytic << "\nnumeric\n"
      << numeric;
  EXPECT_LT(RelMaxError(analytic.col(3), numeric.col(3)), 1e-7);
}

// ---- Monte-Carlo covariance ---------------------------------------------------------------

// The same mid-point integration as the class, of the true motion including side slip (the o
// frame velocity [u, n_y, n_z]): the reference the noisy estimate is compared with.
struct RefState {
  Vector3d alpha = Vector3d::Zero();
  Eigen::Quaterniond dq = Eigen::Quaterniond::Identity();
};
RefState ReferenceIntegration(const std::vector<OdometerSample>& s,
                              const std::vector<Vector3d>& v_o, const SE3& T_b_o) {
  RefState r;
  const Matrix3d R_b_o = T_b_o.R();
  const Matrix3d lever = so3::Hat(T_b_o.p);
  for (size_t k = 0; k + 1 < s.size(); ++k) {
    const double dt = NsToSec(s[k + 1].t_ns - s[k].t_ns);
    const Matrix3d R_k = r.dq.toRotationMatrix();
    const Eigen::Quaterniond dq1 =
        (r.dq * so3::ExpQ(0.5 * (s[k].gyro + s[k + 1].gyro) * dt)).normalized();
    const Vector3d vb_k = R_b_o * v_o[k] + lever * s[k].gyro;
    const Vector3d vb_k1 = R_b_o * v_o[k + 1] + lever * s[k + 1].gyro;
    r.alpha += 0.5 * dt * (R_k * vb_k + dq1.toRotationMatrix() * vb_k1);
    r.dq = dq1;
  }
  return r;
}

TEST(OdometerCovariance, MonteCarloMatchesThePropagatedCovariancePerBlock) {
  const SE3 T_b_o = OffsetWheelFrame();
  const VehicleSim sim(test::CirclePath(6.0, 3.0), T_b_o);
  const double rate = 100.0, t0 = 0.0, t1 = 2.0;
  const auto truth = sim.Samples(t0, t1, rate);
  OdometerNoise noise;  // inflated so that every block is well above round-off
  noise.speed = 0.05;
  noise.lateral = 0.02;
  noise.vertical = 0.01;
  noise.gyro_white = 4e-3;
  noise.gyro_bias_rw = 2e-3;
  const double dt = 1.0 / rate;
  const Vector3d bg0(0.01, -0.005, 0.02);

  std::vector<Vector3d> v_true(truth.size());
  for (size_t k = 0; k < truth.size(); ++k) v_true[k] = Vector3d(truth[k].speed, 0, 0);
  const auto nominal = OdometerPreintegration::FromSamples(truth, noise, T_b_o, Vector3d::Zero());
  {  // The reference integrator agrees with the class on noise-free input.
    const RefState ref = ReferenceIntegration(truth, v_true, T_b_o);
    ASSERT_LT((ref.alpha - nominal.alpha()).norm(), 1e-12);
  }

  std::mt19937 rng(20240501);
  std::normal_distribution<double> n01(0.0, 1.0);
  const int runs = 1500;
  std::vector<Vector9d> errors;
  errors.reserve(runs);
  for (int run = 0; run < runs; ++run) {
    std::vector<OdometerSample> meas = truth;
    std::vector<Vector3d> v_o = v_true;
    Vector3d bg = bg0;
    for (size_t k = 0; k < meas.size(); ++k) {
      if (k > 0) bg += noise.gyro_bias_rw * std::sqrt(dt) * Vector3d(n01(rng), n01(rng), n01(rng));
      const double sw = 1.0 / std::sqrt(dt);
      meas[k].gyro += bg + noise.gyro_white * sw * Vector3d(n01(rng), n01(rng), n01(rng));
      meas[k].speed += noise.speed * sw * n01(rng);
      v_o[k].y() = noise.lateral * sw * n01(rng);  // side slip the encoder does not see
      v_o[k].z() = noise.vertical * sw * n01(rng);
    }
    const auto est = OdometerPreintegration::FromSamples(meas, noise, T_b_o, bg0);
    const RefState ref = ReferenceIntegration(truth, v_o, T_b_o);
    Vector9d e;
    e << est.alpha() - ref.alpha, so3::LogQ(ref.dq.conjugate() * est.delta_q()), bg0 - bg;
    errors.push_back(e);
  }
  Vector9d mean = Vector9d::Zero();
  for (const auto& e : errors) mean += e;
  mean /= runs;
  Matrix9d mc = Matrix9d::Zero();
  for (const auto& e : errors) mc += (e - mean) * (e - mean).transpose();
  mc /= (runs - 1);
  const Matrix9d& P = nominal.covariance();

  const char* names[] = {"alpha", "theta", "bg"};
  for (int r = 0; r < 3; ++r) {
    for (int c = r; c < 3; ++c) {
      const Matrix3d Pb = P.block<3, 3>(3 * r, 3 * c);
      const Matrix3d Mb = mc.block<3, 3>(3 * r, 3 * c);
      // Diagonal blocks relative to themselves; off-diagonal blocks on the correlation scale.
      const double scale =
          std::sqrt(P.block<3, 3>(3 * r, 3 * r).norm() * P.block<3, 3>(3 * c, 3 * c).norm());
      EXPECT_LT((Mb - Pb).norm() / scale, 0.15) << names[r] << "/" << names[c] << "\npropagated\n"
                                                << Pb << "\nmonte carlo\n"
                                                << Mb;
    }
  }
  double worst = 0.0;
  for (int i = 0; i < 9; ++i) worst = std::max(worst, std::abs(mc(i, i) / P(i, i) - 1.0));
  std::cout << "odometer Monte-Carlo (" << runs << " runs): worst variance ratio error " << worst
            << "\n";
  // The slides' per-step variance sigma^2 / dt (densities scaled by 1/sqrt 2 here, bias walk
  // kept) undercounts the white noise by 2: the Monte-Carlo rotation variance is twice it.
  OdometerNoise slides = noise;
  slides.speed /= std::sqrt(2.0);
  slides.lateral /= std::sqrt(2.0);
  slides.vertical /= std::sqrt(2.0);
  slides.gyro_white /= std::sqrt(2.0);
  const Matrix9d P_slides =
      OdometerPreintegration::FromSamples(truth, slides, T_b_o, Vector3d::Zero()).covariance();
  for (int i = 0; i < 6; ++i) {
    std::cout << "  entry " << i << ": Monte-Carlo / slides' propagation "
              << mc(i, i) / P_slides(i, i) << ", / this propagation " << mc(i, i) / P(i, i) << "\n";
  }
  for (int i = 0; i < 3; ++i) EXPECT_GT(mc(i, i) / P_slides(i, i), 1.7) << "entry " << i;
  // The diagonal variances one by one (a 2x error in the per-step noise would show here).
  for (int i = 0; i < 9; ++i) {
    EXPECT_NEAR(mc(i, i) / P(i, i), 1.0, 0.15) << "entry " << i;
  }
}

TEST(OdometerInput, RejectsBadSamplesAndNoise) {
  OdometerNoise bad;
  bad.lateral = 0.0;
  EXPECT_THROW(bad.Validate(), ConfigError);
  const std::vector<OdometerSample> one = {{0, Vector3d::Zero(), 1.0}};
  EXPECT_THROW(OdometerPreintegration::FromSamples(one, {}, SE3(), Vector3d::Zero()), Error);
  std::vector<OdometerSample> back = {{10, Vector3d::Zero(), 1.0}, {5, Vector3d::Zero(), 1.0}};
  EXPECT_THROW(OdometerPreintegration::FromSamples(back, {}, SE3(), Vector3d::Zero()), Error);
  std::vector<OdometerSample> nan = {{0, Vector3d::Zero(), 1.0}, {5, Vector3d::Zero(), NAN}};
  EXPECT_THROW(OdometerPreintegration::FromSamples(nan, {}, SE3(), Vector3d::Zero()), NumericError);
  EXPECT_THROW(OdometerPreintegration({}, SE3(), Vector3d::Zero(), 0.0), NumericError);
}

TEST(OdometerInput, SliceInterpolatesTheEncoderAtTheGyroStamps) {
  std::vector<ImuSample> imu;
  for (int k = 0; k <= 40; ++k) {
    ImuSample x;
    x.t_ns = SecToNs(k * 0.025);
    x.gyro = Vector3d(0, 0, 0.1 * k);
    imu.push_back(x);
  }
  std::vector<WheelSpeed> wheel;
  for (int k = 0; k <= 10; ++k) wheel.push_back({SecToNs(k * 0.1), 1.0 + k});  // 1 + 10 t m/s
  const auto s = SliceOdometer(imu, wheel, SecToNs(0.31), SecToNs(0.72));
  ASSERT_GE(s.size(), 3u);
  EXPECT_EQ(s.front().t_ns, SecToNs(0.31));
  EXPECT_EQ(s.back().t_ns, SecToNs(0.72));
  for (const auto& x : s) EXPECT_NEAR(x.speed, 1.0 + 10.0 * NsToSec(x.t_ns), 1e-9);
  EXPECT_NEAR(s.front().gyro.z(), 0.1 * 0.31 / 0.025, 1e-9);
  // Not covered by the encoder, and a gap in it.
  EXPECT_THROW(SliceOdometer(imu, wheel, SecToNs(0.31), SecToNs(1.2)), Error);
  std::vector<WheelSpeed> gappy = {{0, 1.0}, {SecToNs(0.9), 1.0}, {SecToNs(1.0), 1.0}};
  EXPECT_THROW(SliceOdometer(imu, gappy, SecToNs(0.1), SecToNs(0.5)), Error);
}

// The forward variance the factor states, against the exact one of an encoder that reports white
// noise of sigma on each sample at the IMU stamps (the simulator's): key frames between two
// samples (lidar stamps off the IMU clock), so the first and last speeds are interpolated and
// shared with the neighbouring intervals. alpha is linear in the raw speeds on a straight drive,
// so the exact variance is sigma^2 times the sum of the squared weights of the raw samples. The
// two differ only at the ends, by at most one sample's sigma^2 dt^2: a fraction 1/N of N samples.
TEST(OdometerCovariance, ForwardVarianceMatchesASampledEncoderBetweenKeyFrames) {
  const double dt = 0.01, sigma = 0.05;  // the simulator's 100 Hz and 0.05 m/s per sample
  std::vector<ImuSample> imu;
  std::vector<WheelSpeed> wheel;
  for (int k = 0; k <= 400; ++k) {
    ImuSample x;
    x.t_ns = SecToNs(k * dt);
    imu.push_back(x);
    wheel.push_back({x.t_ns, 8.0});
  }
  OdometerNoise noise;
  noise.speed = sigma * std::sqrt(dt);  // the density the drive states (oxts/noise.txt)
  noise.lateral = noise.vertical = noise.gyro_white = noise.gyro_bias_rw = 1e-12;
  const auto pre = [&](const std::vector<WheelSpeed>& w, int64_t ti, int64_t tj) {
    return OdometerPreintegration::FromSamples(SliceOdometer(imu, w, ti, tj), noise, SE3(),
                                               Vector3d::Zero());
  };
  for (const double length : {0.31, 1.0, 2.5}) {
    for (const double start : {0.5, 0.5043, 0.5071}) {
      const int64_t ti = SecToNs(start), tj = SecToNs(start + length);
      const double base = pre(wheel, ti, tj).alpha().x();
      double exact = 0.0;
      for (size_t k = 0; k < wheel.size(); ++k) {
        std::vector<WheelSpeed> w = wheel;
        w[k].speed += 1.0;
        const double weight = pre(w, ti, tj).alpha().x() - base;
        exact += sigma * sigma * weight * weight;
      }
      const double stated = pre(wheel, ti, tj).covariance()(odo::kP, odo::kP);
      const double n = length / dt;
      EXPECT_LT(std::abs(stated / exact - 1.0), 1.0 / n)
          << "key frames " << start << " s + " << length << " s: stated " << stated << ", exact "
          << exact;
      std::cout << "key frames " << start << " s + " << length << " s: stated / exact forward "
                << "variance " << stated / exact << "\n";
    }
  }
}

}  // namespace
}  // namespace fusemap
