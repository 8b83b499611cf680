// The encoder's three densities calibrated each on its own (KeyFrameGraphConfig::
// calibrate_wheel_noise): a drive whose encoder is told the wrong density on each of them (the
// forward speed too tight, the sideways constraint far too loose), with lidar steps of stated
// noise beside it, gets each density's scale back, and its steps nearer the truth than with one
// scale for the whole covariance; with slips added, the Huber loss on the wheel factors keeps
// them from pulling the steps sideways.
#include <gtest/gtest.h>

#include <Eigen/Cholesky>
#include <Eigen/Geometry>
#include <array>
#include <cmath>
#include <iostream>
#include <random>

#include "fusemap/backend/keyframe_graph.h"
#include "fusemap/core/error.h"
#include "fusemap/core/so3.h"
#include "fusemap/factors/odometer_factor.h"

namespace fusemap {
namespace {

// The density each of the encoder's three is told [m/s/sqrt(Hz)], and the true variances as
// multiples of that: forward speed, lateral, vertical.
constexpr double kStated = 0.05;
constexpr std::array<double, 3> kTrueScales = {4.0, 0.1, 1.0};

struct Drive {
  static constexpr int kFrames = 800;
  static constexpr int kSamples = 50;  // per key frame at 100 Hz
  static constexpr double kDt = 0.01;
  std::vector<SE3> truth;
  std::unique_ptr<KeyFrameGraph> graph;

  /// `jolts`: every 40th key frame's interval the vehicle also slides sideways at 1 m/s for
  /// 0.2 s (a slip no white density describes); `huber`: the wheel factors with a Huber loss at
  /// 4 (noise.wheel_loss).
  Drive(uint32_t seed, bool by_part, bool jolts = false, bool huber = false) {
    std::mt19937 rng(seed);
    std::normal_distribution<double> n(0.0, 1.0);
    // The vehicle: 5 m/s forward with a slowly swinging yaw rate. Its true velocity also has a
    // small sideways and vertical part (what the encoder's constraint takes as noise), and the
    // encoder reads the forward speed with noise; per sample a white density sigma is
    // sigma / sqrt(dt). The truth is integrated sample by sample (trapezoid for the yaw, the
    // velocity at the mean of the two samples' in the step's middle attitude).
    Eigen::Vector3d sigma;
    for (int i = 0; i < 3; ++i) sigma(i) = kStated * std::sqrt(kTrueScales[i] / kDt);
    std::vector<OdometerSample> samples;
    double yaw = 0.0;
    Eigen::Vector3d p = Eigen::Vector3d::Zero(), v_prev = Eigen::Vector3d::Zero();
    for (int s = 0; s <= kFrames * kSamples; ++s) {
      const double t = s * kDt;
      const double rate = 0.2 * std::sin(0.06 * t);
      Eigen::Vector3d v(5.0, sigma(1) * n(rng), sigma(2) * n(rng));
      if (jolts && s % (40 * kSamples) >= 10 && s % (40 * kSamples) < 30) v.y() += 1.0;
      if (s > 0) {
        const double rate_prev = samples.back().gyro.z();
        const double mid = yaw + 0.25 * (rate_prev + rate) * kDt;
        p += Eigen::AngleAxisd(mid, Eigen::Vector3d::UnitZ()) * (0.5 * (v_prev + v)) * kDt;
        yaw += 0.5 * (rate_prev + rate) * kDt;
      }
      v_prev = v;
      samples.push_back({static_cast<int64_t>(s) * 10'000'000LL, Eigen::Vector3d(0.0, 0.0, rate),
                         5.0 + sigma(0) * n(rng)});
      if (s % kSamples == 0) {
        truth.emplace_back(Eigen::Quaterniond(Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ())), p);
      }
    }
    KeyFrameGraphConfig c;
    c.use.imu = false;  // the speed-bias blocks stay at 0: the gyro is exact here
    c.calibrate_wheel_noise = by_part;
    if (huber) c.wheel_loss = RobustLoss::kHuber;
    graph = std::make_unique<KeyFrameGraph>(c);
    for (int k = 0; k < kFrames; ++k) {
      NavState st;
      st.t_ns = samples[static_cast<size_t>(k * kSamples)].t_ns;
      st.p = truth[static_cast<size_t>(k)].p;
      st.q = truth[static_cast<size_t>(k)].q;
      graph->AddKeyFrame(st);
    }
    NavState prior;
    prior.q = truth[0].q;
    graph->AddPrior(0, prior, 1e-6 * Matrix6d::Identity(), Matrix9d::Identity());
    // Lidar steps, stated rightly, about as good as the encoder truly is on each axis (its step
    // sigmas over 0.5 s: forward 0.071 m, lateral 0.011 m, vertical 0.035 m), so the encoder
    // keeps a good part of each density's dimension.
    Matrix6d lidar = Matrix6d::Zero();
    lidar.diagonal() << 0.05 * 0.05, 0.01 * 0.01, 0.03 * 0.03, 1e-3 * 1e-3, 1e-3 * 1e-3,
        1e-3 * 1e-3;
    const Matrix6d L = lidar.llt().matrixL();
    OdometerNoise stated;
    stated.speed = stated.lateral = stated.vertical = kStated;
    for (int k = 1; k < kFrames; ++k) {
      const SE3 step = truth[static_cast<size_t>(k - 1)].Inverse() * truth[static_cast<size_t>(k)];
      Vector6d w;
      for (int i = 0; i < 6; ++i) w(i) = n(rng);
      const Vector6d e = L * w;
      graph->AddLidarOdometry(
          k - 1, k, SE3(step.q * so3::ExpQ(e.tail<3>()), step.p + step.q * e.head<3>()), lidar);
      const std::vector<OdometerSample> slice(samples.begin() + (k - 1) * kSamples,
                                              samples.begin() + k * kSamples + 1);
      auto pre = std::make_shared<OdometerPreintegration>(OdometerPreintegration::FromSamples(
          slice, stated, SE3::Identity(), Eigen::Vector3d::Zero()));
      graph->AddWheelFactor(k - 1, k,
                            std::make_unique<OdometerFactor>(pre, OdometerFactor::Mode::kFull,
                                                             /*estimate_scale=*/false));
    }
    graph->Optimize(SolveKind::kBatch);
  }

  // RMS error of the estimated steps' translation against the true ones, per body axis [m].
  Eigen::Vector3d StepRmse() const {
    Eigen::Vector3d s = Eigen::Vector3d::Zero();
    for (int k = 1; k < kFrames; ++k) {
      const SE3& a = truth[static_cast<size_t>(k - 1)];
      const SE3& b = truth[static_cast<size_t>(k)];
      const Eigen::Vector3d e =
          (graph->Pose(k - 1).Inverse() * graph->Pose(k)).p - (a.Inverse() * b).p;
      s += e.cwiseAbs2();
    }
    return (s / (kFrames - 1)).cwiseSqrt();
  }
};

TEST(WheelNoiseScales, CalibrationRecoversEachDensityAndBeatsOneScale) {
  double parts_error = 0.0, one_error = 0.0;
  for (uint32_t seed : {31u, 32u, 33u}) {
    Drive parts(seed, true);
    const auto rounds = parts.graph->CalibrateCovarianceScales({FactorType::kWheel}, 20);
    ASSERT_FALSE(rounds.empty());
    const std::array<double, 3>& s = parts.graph->WheelNoiseScales();
    std::cout << "seed " << seed << ": " << rounds.size() << " rounds, density scales " << s[0]
              << " " << s[1] << " " << s[2];
    // Each density keeps a good part of its ~800 dimensions: its scale is known to well under
    // 10 % (1 sigma), a little more for the Hutchinson estimate of the absorbed part; the
    // rounds stop at 2 % movement. Tolerance 20 %.
    for (size_t i = 0; i < 3; ++i) {
      EXPECT_NEAR(s[i] / kTrueScales[i], 1.0, 0.2) << kWheelNoiseParts[i] << ", seed " << seed;
    }
    EXPECT_DOUBLE_EQ(parts.graph->CovarianceScale(FactorType::kWheel), 1.0);
    EXPECT_EQ(rounds.back().scales.count("wheel:lateral"), 1u);
    Drive one(seed, false);
    one.graph->CalibrateCovarianceScales({FactorType::kWheel}, 20);
    const Eigen::Vector3d ep = parts.StepRmse(), eo = one.StepRmse();
    std::cout << "; one scale " << one.graph->CovarianceScale(FactorType::kWheel)
              << "; step RMSE per axis [m] " << ep.transpose() << " against " << eo.transpose()
              << " with one scale\n";
    parts_error += ep.norm();
    one_error += eo.norm();
  }
  EXPECT_LT(parts_error, one_error);
}

// A slip of 0.2 m sideways every 40 key frames: with the Huber loss (noise.wheel_loss) the
// steps end nearer the truth sideways than without it and the same on the other axes, each
// density calibrated in both.
TEST(WheelNoiseScales, AHuberLossKeepsSlipsFromPullingTheSteps) {
  for (uint32_t seed : {51u, 52u}) {
    Drive huber(seed, true, /*jolts=*/true, /*huber=*/true), plain(seed, true, true, false);
    huber.graph->CalibrateCovarianceScales({FactorType::kWheel}, 20);
    plain.graph->CalibrateCovarianceScales({FactorType::kWheel}, 20);
    const Eigen::Vector3d eh = huber.StepRmse(), ep = plain.StepRmse();
    std::cout << "seed " << seed << ": step RMSE per axis [m] " << eh.transpose()
              << " with the loss, " << ep.transpose() << " without\n";
    // Sideways, where the slips are: measured 0.58 and 0.63 of the error without the loss.
    EXPECT_LT(eh.y(), 0.75 * ep.y()) << "seed " << seed;
    // Forward and vertical the slips do not touch: the same within 2 %.
    EXPECT_LT(eh.x(), 1.02 * ep.x()) << "seed " << seed;
    EXPECT_LT(eh.z(), 1.02 * ep.z()) << "seed " << seed;
  }
}

TEST(WheelNoiseScales, OffLeavesThemAtOneAndSetByHandTheyReweight) {
  Drive drive(41, false);
  const auto rounds = drive.graph->CalibrateCovarianceScales({FactorType::kWheel}, 3);
  for (const double s : drive.graph->WheelNoiseScales()) EXPECT_DOUBLE_EQ(s, 1.0);
  EXPECT_EQ(rounds.back().scales.count("wheel:lateral"), 0u);
  EXPECT_THROW(drive.graph->SetWheelNoiseScales({1, 0, 1}), ConfigError);
  EXPECT_THROW(drive.graph->SetWheelNoiseScales({1, 1, std::nan("")}), ConfigError);
  // Every density's variance doubled but the gyro's: the wheel chi^2 falls by a little less
  // than half (the rotation rows are mostly the gyro's).
  const double before = drive.graph->Consistency(false).by_type.at("wheel").chi2;
  drive.graph->SetWheelNoiseScales({2, 2, 2});
  const double after = drive.graph->Consistency(false).by_type.at("wheel").chi2;
  EXPECT_LT(after, 0.75 * before);
  EXPECT_GT(after, 0.5 * before);
  // And back: the factors re-integrated with the configured densities weigh as before.
  drive.graph->SetWheelNoiseScales({1, 1, 1});
  EXPECT_NEAR(drive.graph->Consistency(false).by_type.at("wheel").chi2, before, 1e-9 * before);
}

}  // namespace
}  // namespace fusemap
