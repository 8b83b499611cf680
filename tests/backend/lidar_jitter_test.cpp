// Lidar odometry whose error is mostly each key frame's own (a scan-to-map front end's
// registration error against its local map) plus a little drift: the steps' errors are then
// e_j - e_i, anti-correlated from step to step. A graph that states them as white steps with their
// true total covariance weighs the long spans between position fixes n times a step's variance,
// while the front end's error over them hardly grows; the jitter model
// (noise.lidar_jitter_share, lidar_jitter_factor.h) states it and follows the odometry over them.
#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <vector>

#include "fusemap/backend/keyframe_graph.h"
#include "fusemap/core/so3.h"

namespace fusemap {
namespace {

constexpr int kKeyFrames = 400;
constexpr int kFixEvery = 40;  // a position fix every 40 key frames (80 m)
constexpr double kJitterP = 0.005, kJitterTheta = 2e-4;  // per key frame, per axis
constexpr double kDriftP = 0.001, kDriftTheta = 4e-5;    // per step, per axis (random walk)
constexpr double kFixSigma = 0.05;

Vector6d Draw(std::mt19937& rng, double sp, double st) {
  std::normal_distribution<double> n(0.0, 1.0);
  Vector6d v;
  v << sp * n(rng), sp * n(rng), sp * n(rng), st * n(rng), st * n(rng), st * n(rng);
  return v;
}

SE3 Perturbed(const SE3& T, const Vector6d& e) {
  return SE3(T.q * so3::ExpQ(e.tail<3>()), T.p + T.q * e.head<3>());
}

struct Drive {
  std::vector<SE3> truth, odometry;
  std::vector<Eigen::Vector3d> fixes;  // at key frames 0, kFixEvery, ...
};

// A 2 m step per key frame along a wavy road with hills.
Drive Simulate(uint32_t seed) {
  std::mt19937 rng(seed);
  Drive d;
  Vector6d drift = Vector6d::Zero();
  double yaw = 0.0;
  Eigen::Vector3d p = Eigen::Vector3d::Zero();
  std::normal_distribution<double> n(0.0, 1.0);
  for (int k = 0; k < kKeyFrames; ++k) {
    yaw += 0.03 * std::sin(k / 25.0);
    const double pitch = 0.02 * std::sin(k / 60.0);
    const Eigen::Quaterniond q = Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()) *
                                 Eigen::AngleAxisd(pitch, Eigen::Vector3d::UnitY());
    if (k > 0) p += q * Eigen::Vector3d(2.0, 0.0, 0.0);
    d.truth.emplace_back(q, p);
    if (k > 0) drift += Draw(rng, kDriftP, kDriftTheta);
    d.odometry.push_back(Perturbed(d.truth.back(), drift + Draw(rng, kJitterP, kJitterTheta)));
    if (k % kFixEvery == 0) {
      d.fixes.push_back(p + kFixSigma * Eigen::Vector3d(n(rng), n(rng), n(rng)));
    }
  }
  return d;
}

// Position RMSE of the solved key frames; share 0: white steps with the true total covariance.
double Solve(const Drive& d, double share) {
  KeyFrameGraphConfig c;
  c.use.imu = false;
  KeyFrameGraph g(c);
  Matrix6d C = Matrix6d::Zero();
  C.diagonal().head<3>().setConstant(2 * kJitterP * kJitterP + kDriftP * kDriftP);
  C.diagonal().tail<3>().setConstant(2 * kJitterTheta * kJitterTheta + kDriftTheta * kDriftTheta);
  for (int k = 0; k < kKeyFrames; ++k) {
    NavState s;
    s.t_ns = static_cast<int64_t>(k) * 200'000'000;
    s.q = d.odometry[k].q;  // the odometry as the start
    s.p = d.odometry[k].p;
    g.AddKeyFrame(s);
    if (k == 0) {
      NavState prior = s;
      prior.q = d.truth[0].q;
      prior.p = d.truth[0].p;
      g.AddPrior(0, prior, 1e-6 * Matrix6d::Identity(), Matrix9d::Identity());
      continue;
    }
    const SE3 step = d.odometry[k - 1].Inverse() * d.odometry[k];
    if (share > 0.0) {
      g.AddLidarOdometryWithJitter(k - 1, k, step, (1.0 - share) * C);
      if (k == 1) g.AddLidarJitterPrior(0, 0.5 * share * C);
      g.AddLidarJitterPrior(k, 0.5 * share * C);
    } else {
      g.AddLidarOdometry(k - 1, k, step, C);
    }
  }
  for (size_t i = 0; i < d.fixes.size(); ++i) {
    g.AddGnss(static_cast<int>(i) * kFixEvery, d.fixes[i],
              kFixSigma * kFixSigma * Eigen::Matrix3d::Identity());
  }
  g.Optimize(SolveKind::kBatch);
  double sum = 0.0;
  for (int k = 0; k < kKeyFrames; ++k) sum += (g.Pose(k).p - d.truth[k].p).squaredNorm();
  return std::sqrt(sum / kKeyFrames);
}

TEST(LidarJitter, StatedJitterBeatsWhiteStepsWithTheSameTotal) {
  const double share = 2 * kJitterP * kJitterP / (2 * kJitterP * kJitterP + kDriftP * kDriftP);
  double white_sum = 0.0, jitter_sum = 0.0;
  for (uint32_t seed = 1; seed <= 3; ++seed) {
    const Drive d = Simulate(seed);
    const double white = Solve(d, 0.0), jitter = Solve(d, share);
    RecordProperty("seed" + std::to_string(seed),
                   std::to_string(white) + " / " + std::to_string(jitter));
    // Each drive: no worse than the white steps (1 % tolerance).
    EXPECT_LT(jitter, white * 1.01) << "seed " << seed;
    white_sum += white;
    jitter_sum += jitter;
  }
  // Together: at least 20 % closer to the truth.
  EXPECT_LT(jitter_sum, 0.8 * white_sum) << white_sum / 3 << " vs " << jitter_sum / 3;
}

TEST(LidarJitter, ZeroJitterIsTheWhiteStep) {
  // A share near 0 leaves the steps with (almost) all of C: the same solution as without.
  const Drive d = Simulate(7);
  EXPECT_NEAR(Solve(d, 1e-9), Solve(d, 0.0), 1e-6);
}

}  // namespace
}  // namespace fusemap
