#include "fusemap/factors/odometer_factor.h"

#include <ceres/ceres.h>
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <iostream>
#include <random>

#include "fusemap/core/error.h"
#include "fusemap/core/so3.h"
#include "fusemap/factors/imu_factor.h"
#include "fusemap/factors/pose_manifold.h"
#include "test_support.h"
#include "vehicle_sim.h"

namespace fusemap {
namespace {

using Eigen::Vector3d;
using test::RelMaxError;
using test::VehicleSim;
using Mode = OdometerFactor::Mode;

SE3 WheelFrame() {
  return SE3(Eigen::Quaterniond(Eigen::AngleAxisd(0.2, Vector3d(0.1, 0.3, 1.0).normalized())),
             Vector3d(0.35, -0.1, 0.5));
}

std::shared_ptr<OdometerPreintegration> FigureEightPreintegration(const Vector3d& bg) {
  const VehicleSim sim(test::FigureEightPath(30, 15, 2, 40), WheelFrame());
  auto samples = sim.Samples(2.0, 4.0, 100.0);
  for (auto& s : samples) s.gyro += bg;
  OdometerNoise noise;
  noise.gyro_white = 2e-3;
  noise.gyro_bias_rw = 5e-4;
  return std::make_shared<OdometerPreintegration>(
      OdometerPreintegration::FromSamples(samples, noise, WheelFrame(), bg, 1.0));
}

struct States {
  double pose_i[7], sb_i[9], pose_j[7], scale[1];
};

States TruthPlusOffsets(double k) {
  const VehicleSim sim(test::FigureEightPath(30, 15, 2, 40), WheelFrame());
  SE3 Ti = sim.PoseB(2.0), Tj = sim.PoseB(4.0);
  Tj.p += Vector3d(0.3, -0.2, 0.1) * k;
  Tj.q = Tj.q * so3::ExpQ(Vector3d(0.2, -0.1, 0.3) * k);
  States s;
  PoseToArray(Ti, s.pose_i);
  PoseToArray(Tj, s.pose_j);
  for (int i = 0; i < 9; ++i) s.sb_i[i] = 0.1 * (i - 4);  // v and ba are unused
  s.sb_i[6] = 0.001 + 0.002 * k;
  s.sb_i[7] = -0.002 * k;
  s.sb_i[8] = 0.003 * k;
  s.scale[0] = 1.0 + 0.05 * k;
  return s;
}

Eigen::VectorXd Eval(const OdometerFactor& f, const States& s, double** jac) {
  const double* params[4] = {s.pose_i, s.sb_i, s.pose_j, s.scale};
  Eigen::VectorXd r(f.num_residuals());
  f.Evaluate(params, r.data(), jac);
  return r;
}

TEST(OdometerFactor, AnalyticJacobiansMatchCentralDifferencesThroughTheRetraction) {
  const Vector3d lin_bg(0.001, -0.001, 0.0);
  for (Mode mode : {Mode::kFull, Mode::kPositionOnly}) {
    for (bool with_scale : {false, true}) {
      const OdometerFactor f(FigureEightPreintegration(lin_bg), mode, with_scale);
      const int n = f.num_residuals();
      const int blocks = with_scale ? 4 : 3;
      ASSERT_EQ(static_cast<int>(f.parameter_block_sizes().size()), blocks);
      for (double k : {0.0, 1.0, 4.0}) {
        const States s = TruthPlusOffsets(k);
        std::vector<double> J0(n * 7), J1(n * 9), J2(n * 7), J3(n);
        double* jac[4] = {J0.data(), J1.data(), J2.data(), J3.data()};
        Eval(f, s, jac);
        for (int b = 0; b < blocks; ++b) {
          const int tangent = (b == 0 || b == 2) ? 6 : (b == 1 ? 9 : 1);
          const auto eval = [&](const Eigen::VectorXd& d) -> Eigen::VectorXd {
            States t = s;
            double* dst[4] = {t.pose_i, t.sb_i, t.pose_j, t.scale};
            const double* src[4] = {s.pose_i, s.sb_i, s.pose_j, s.scale};
            if (tangent == 6) {
              PoseManifold().Plus(src[b], d.data(), dst[b]);
            } else {
              for (int i = 0; i < tangent; ++i) dst[b][i] = src[b][i] + d[i];
            }
            return Eval(f, t, nullptr);
          };
          const Eigen::MatrixXd num = test::NumericJacobian(eval, tangent, 1e-6);
          Eigen::MatrixXd ana;
          if (tangent == 6) {
            double P[42];
            PoseManifold().PlusJacobian(b == 0 ? s.pose_i : s.pose_j, P);
            ana = Eigen::Map<Eigen::Matrix<double, Eigen::Dynamic, 7, Eigen::RowMajor>>(jac[b], n,
                                                                                        7) *
                  Eigen::Map<Eigen::Matrix<double, 7, 6, Eigen::RowMajor>>(P);
          } else {
            ana =
                Eigen::Map<Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>(
                    jac[b], n, tangent);
          }
          EXPECT_LT(RelMaxError(ana, num), 1e-6)
              << "mode " << static_cast<int>(mode) << " scale " << with_scale << " block " << b
              << " offset " << k << "\nanalytic\n"
              << ana << "\nnumeric\n"
              << num;
        }
      }
    }
  }
}

TEST(OdometerFactor, ZeroAtTheTruthAndWeightedBySqrtInformation) {
  const auto pre = FigureEightPreintegration(Vector3d::Zero());
  const OdometerFactor f(pre, Mode::kFull, false);
  States s = TruthPlusOffsets(0.0);
  s.sb_i[6] = s.sb_i[7] = s.sb_i[8] = 0.0;
  EXPECT_LT(Eval(f, s, nullptr).norm(), 1e-2);
  const Eigen::MatrixXd L = f.sqrt_information();
  const Eigen::MatrixXd P = pre->covariance().topLeftCorner<6, 6>();
  EXPECT_LT((L.transpose() * L * P - Eigen::MatrixXd::Identity(6, 6)).cwiseAbs().maxCoeff(), 1e-6);
  const OdometerFactor g(pre, Mode::kPositionOnly, false);
  EXPECT_EQ(g.num_residuals(), 3);
  EXPECT_THROW(OdometerFactor(nullptr, Mode::kFull, false), Error);
}

// Why kPositionOnly may use the marginal P_pp beside an IMU factor: for a ground vehicle the gyro
// share of the encoder position covariance (the part both factors see) is small.
TEST(OdometerFactor, GyroShareOfThePositionCovarianceIsSmallForAGroundVehicle) {
  const VehicleSim sim(test::CirclePath(10.0, 1.0), WheelFrame());
  const auto samples = sim.Samples(0.0, 1.0, 30.0);  // 1 m between key frames at 1 m/s, 30 Hz
  OdometerNoise with_gyro;  // defaults: 0.02 m/s/sqrt(Hz) encoder, 1.7e-4 rad/s/sqrt(Hz) gyro
  OdometerNoise without = with_gyro;
  without.gyro_white = 1e-12;
  without.gyro_bias_rw = 1e-12;
  const auto a =
      OdometerPreintegration::FromSamples(samples, with_gyro, WheelFrame(), Vector3d::Zero());
  const auto b =
      OdometerPreintegration::FromSamples(samples, without, WheelFrame(), Vector3d::Zero());
  const double share = 1.0 - b.covariance().topLeftCorner<3, 3>().trace() /
                                 a.covariance().topLeftCorner<3, 3>().trace();
  std::cout << "gyro share of the encoder position covariance over 1 m: " << share << "\n";
  EXPECT_LT(share, 0.01);
}

// ---- scale recovery on a simulated drive ---------------------------------------------------

struct PositionPrior {
  PositionPrior(const Vector3d& p, double sigma) : p_(p), sigma_(sigma) {}
  template <typename T>
  bool operator()(const T* pose, T* r) const {
    for (int i = 0; i < 3; ++i) r[i] = (pose[i] - T(p_[i])) / T(sigma_);
    return true;
  }
  Vector3d p_;
  double sigma_;
};

struct DriveResult {
  double scale = 0.0;
  double scale_sigma = 0.0;
  double max_pos_err = 0.0;
  bool usable = false;
};

// A 120 s figure-eight drive over hills (~4 m/s), key frames every second, GNSS-like position
// priors (sigma 3 cm) on every key frame, the encoder under-reading by 2% (true scale 1.02).
// with_imu: IMU factors + encoder factors kPositionOnly; else encoder factors kFull alone.
DriveResult SimulatedDrive(bool with_imu) {
  const SE3 T_b_o = WheelFrame();
  const VehicleSim sim(test::FigureEightPath(40, 20, 1.5, 60), T_b_o);
  const double rate = 100.0, duration = 120.0, true_scale = 1.02, gnss_sigma = 0.03;
  const Vector3d bg_true(0.002, -0.001, 0.003), ba_true(0.02, -0.03, 0.01);
  ImuNoise imu_noise;
  OdometerNoise odo_noise;
  odo_noise.gyro_white = imu_noise.gyro_white;
  odo_noise.gyro_bias_rw = imu_noise.gyro_bias_rw;

  std::mt19937 rng(1234);
  std::normal_distribution<double> n01(0.0, 1.0);
  auto randn3 = [&] { return Vector3d(n01(rng), n01(rng), n01(rng)); };
  const double sw = std::sqrt(rate);
  std::vector<ImuSample> imu;
  std::vector<OdometerSample> odo;
  const int n = static_cast<int>(duration * rate);
  for (int k = 0; k <= n; ++k) {
    const double t = k / rate;
    ImuSample s;
    s.t_ns = SecToNs(t);
    s.gyro = sim.Gyro(t) + bg_true + imu_noise.gyro_white * sw * randn3();
    s.acc = sim.SpecificForce(t) + ba_true + imu_noise.acc_white * sw * randn3();
    imu.push_back(s);
    odo.push_back({s.t_ns, s.gyro, sim.Speed(t) / true_scale + odo_noise.speed * sw * n01(rng)});
  }

  const int per_kf = static_cast<int>(rate);
  const int num_kf = n / per_kf + 1;
  std::vector<std::array<double, 7>> poses(num_kf);
  std::vector<std::array<double, 9>> sbs(num_kf);
  double scale = 1.0;
  ceres::Problem problem;
  std::vector<SE3> truth(num_kf);
  for (int i = 0; i < num_kf; ++i) {
    const double t = i * 1.0;
    truth[i] = sim.PoseB(t);
    SE3 init = truth[i];
    init.p += 0.3 * randn3();
    init.q = init.q * so3::ExpQ(0.03 * randn3());
    PoseToArray(init, poses[i].data());
    NavState x;
    x.v = sim.VelocityB(t) + 0.2 * randn3();
    SpeedBiasToArray(x, sbs[i].data());
    problem.AddParameterBlock(poses[i].data(), 7, new PoseManifold);
    if (with_imu || i == 0) problem.AddParameterBlock(sbs[i].data(), 9);
    const Vector3d fix = truth[i].p + gnss_sigma * randn3();
    problem.AddResidualBlock(
        new ceres::AutoDiffCostFunction<PositionPrior, 3, 7>(new PositionPrior(fix, gnss_sigma)),
        nullptr, poses[i].data());
  }
  problem.AddParameterBlock(&scale, 1);
  problem.SetParameterLowerBound(&scale, 0, 0.5);
  problem.SetParameterUpperBound(&scale, 0, 2.0);
  // Without the IMU, one bias for the whole drive (speed and accelerometer bias are not
  // observed by these factors and stay fixed).
  if (!with_imu)
    problem.SetManifold(sbs[0].data(), new ceres::SubsetManifold(9, {0, 1, 2, 3, 4, 5}));

  for (int i = 0; i + 1 < num_kf; ++i) {
    const std::vector<OdometerSample> slice(odo.begin() + i * per_kf,
                                            odo.begin() + (i + 1) * per_kf + 1);
    auto pre = std::make_shared<OdometerPreintegration>(
        OdometerPreintegration::FromSamples(slice, odo_noise, T_b_o, Vector3d::Zero(), 1.0));
    double* sb = with_imu ? sbs[i].data() : sbs[0].data();
    problem.AddResidualBlock(
        new OdometerFactor(pre, with_imu ? Mode::kPositionOnly : Mode::kFull, true), nullptr,
        {poses[i].data(), sb, poses[i + 1].data(), &scale});
    if (with_imu) {
      const std::vector<ImuSample> islice(imu.begin() + i * per_kf,
                                          imu.begin() + (i + 1) * per_kf + 1);
      auto ipre = std::make_shared<ImuPreintegration>(
          ImuPreintegration::FromSamples(islice, imu_noise, Vector3d::Zero(), Vector3d::Zero()));
      problem.AddResidualBlock(
          new ImuFactor(ipre), nullptr,
          {poses[i].data(), sbs[i].data(), poses[i + 1].data(), sbs[i + 1].data()});
    }
  }

  ceres::Solver::Options options;
  options.linear_solver_type = ceres::SPARSE_NORMAL_CHOLESKY;
  options.max_num_iterations = 50;
  options.num_threads = 1;
  ceres::Solver::Summary summary;
  ceres::Solve(options, &problem, &summary);

  DriveResult out;
  out.usable = summary.IsSolutionUsable();
  out.scale = scale;
  for (int i = 0; i < num_kf; ++i) {
    out.max_pos_err =
        std::max(out.max_pos_err, (PoseFromArray(poses[i].data()).p - truth[i].p).norm());
  }
  ceres::Covariance::Options copt;
  ceres::Covariance cov(copt);
  std::vector<std::pair<const double*, const double*>> blocks = {{&scale, &scale}};
  if (cov.Compute(blocks, &problem)) {
    double c = 0.0;
    cov.GetCovarianceBlock(&scale, &scale, &c);
    out.scale_sigma = std::sqrt(c);
  }
  return out;
}

TEST(OdometerScale, RecoveredWithin0p2PercentWithImuAndGnss) {
  const DriveResult r = SimulatedDrive(true);
  ASSERT_TRUE(r.usable);
  const double err = std::abs(r.scale / 1.02 - 1.0);
  std::cout << "IMU + encoder (position only) + GNSS: scale " << r.scale << ", error " << err * 100
            << " %, sigma " << r.scale_sigma / 1.02 * 100 << " %, max key-frame position error "
            << r.max_pos_err << " m\n";
  EXPECT_LT(err, 0.002);
  EXPECT_LT(r.max_pos_err, 0.1);
}

TEST(OdometerScale, RecoveredWithin0p2PercentWithEncoderAndGyroAlone) {
  const DriveResult r = SimulatedDrive(false);
  ASSERT_TRUE(r.usable);
  const double err = std::abs(r.scale / 1.02 - 1.0);
  std::cout << "encoder + gyro (full) + GNSS: scale " << r.scale << ", error " << err * 100
            << " %, sigma " << r.scale_sigma / 1.02 * 100 << " %, max key-frame position error "
            << r.max_pos_err << " m\n";
  EXPECT_LT(err, 0.002);
  EXPECT_LT(r.max_pos_err, 0.1);
}

}  // namespace
}  // namespace fusemap
