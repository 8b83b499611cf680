// Lidar odometry and loops stated too loose, with loops as their only redundancy (no IMU): the
// calibration cannot scale either alone, but scales the two together from the loops'
// misclosures. Left at the configured covariance, the path claims slack that consistent GNSS
// fixes then fill with their own noise, so the fixes make the aligned trajectory worse than the
// loops alone; with the common scale they do not.
#include <gtest/gtest.h>

#include <cmath>
#include <iostream>

#include "fusemap/backend/keyframe_graph.h"
#include "fusemap/eval/alignment.h"
#include "fusemap/testing/simulated_drive.h"

namespace fusemap {
namespace {

// Stated lidar and loop covariance over the one the noise is drawn with: on the simulated KITTI
// 00 route with the gyro deskew, the registration covariance (noise.lidar_covariance_scale 10)
// states about 20 times what its loop misclosures show without the IMU (chi^2 / redundancy
// 0.048 and 0.053).
constexpr double kOverstated = 25.0;

SimulatedDriveOptions Drive(uint32_t seed) {
  SimulatedDriveOptions o;
  o.num_keyframes = 300;
  o.radius_m = 40.0;
  o.speed_mps = 5.0;  // a lap is ~200 key frames
  o.loop_every = 3;
  // Loops are registrations as the lidar steps are: the same noise. With it neither type keeps
  // a quarter of its dimension as redundancy (lidar ~8 %, loops ~22 %), as on the route.
  o.loop_sigma_p = o.lidar_sigma_p;
  o.loop_sigma_theta = o.lidar_sigma_theta;
  o.imu = false;
  o.gnss_sigma_h = 1.0;  // the route's receiver: 1 m / 2 m, white
  o.gnss_sigma_v = 2.0;
  o.seed = seed;
  return o;
}

// SE(3)-aligned position RMSE of the key frames against the truth.
double AlignedRmse(const KeyFrameGraph& g, const SimulatedDrive& d) {
  const int n = g.NumKeyFrames();
  Eigen::Matrix3Xd est(3, n), ref(3, n);
  for (int k = 0; k < n; ++k) {
    est.col(k) = g.Pose(k).p;
    ref.col(k) = d.truth[static_cast<size_t>(k)].p;
  }
  const eval::Sim3Transform T = eval::Umeyama(est, ref, /*with_scale=*/false);
  const Eigen::Matrix3Xd aligned = (T.R * est).colwise() + T.t;
  return std::sqrt((aligned - ref).colwise().squaredNorm().mean());
}

struct Solved {
  double rmse = 0.0;
  double lidar_scale = 1.0, loop_scale = 1.0;
  bool joint = false;
};

Solved Solve(const SimulatedDrive& d, bool gnss, bool calibrate) {
  KeyFrameGraphConfig c;
  c.use.imu = false;
  c.use.gnss = gnss;
  c.T_b_l = d.options.T_b_l;
  c.p_b_a = d.options.p_b_a;
  c.loop_loss = RobustLoss::kNone;  // Gaussian noise, Gaussian model
  KeyFrameGraph g(c);
  for (int k = 0; k < d.options.num_keyframes; ++k) AddToGraph(d, k, g);
  g.SetCovarianceScale(FactorType::kLidar, kOverstated);
  g.SetCovarianceScale(FactorType::kLoop, kOverstated);
  g.Optimize(SolveKind::kBatch);
  Solved s;
  if (calibrate) {
    const auto rounds = g.CalibrateCovarianceScales({FactorType::kLidar, FactorType::kLoop}, 5);
    s.joint = !rounds.empty() && rounds.front().chi2_per_redundancy.count(kJointLidarLoop) == 1 &&
              rounds.front().chi2_per_redundancy.count("lidar") == 0;
  }
  s.rmse = AlignedRmse(g, d);
  s.lidar_scale = g.CovarianceScale(FactorType::kLidar);
  s.loop_scale = g.CovarianceScale(FactorType::kLoop);
  return s;
}

TEST(LidarLoopJointScale, GnssAfterLoopsNoWorseOnceBothScalesAreEstimatedTogether) {
  constexpr int kDrives = 3;
  double loops = 0.0, with_joint = 0.0, configured = 0.0;
  for (int i = 0; i < kDrives; ++i) {
    const SimulatedDrive d = SimulateDrive(Drive(11 + i));
    const Solved a = Solve(d, /*gnss=*/false, /*calibrate=*/true);
    const Solved b = Solve(d, /*gnss=*/true, /*calibrate=*/true);
    const Solved c = Solve(d, /*gnss=*/true, /*calibrate=*/false);
    ASSERT_TRUE(a.joint) << "drive " << i;
    ASSERT_TRUE(b.joint) << "drive " << i;
    // One common step: the two scales keep their ratio, and come back near the noise's.
    EXPECT_DOUBLE_EQ(b.lidar_scale, b.loop_scale);
    EXPECT_GT(b.lidar_scale, 0.5);
    EXPECT_LT(b.lidar_scale, 2.0);
    loops += a.rmse * a.rmse;
    with_joint += b.rmse * b.rmse;
    configured += c.rmse * c.rmse;
    std::cout << "drive " << i << ": loops " << a.rmse << " m, + GNSS " << b.rmse
              << " m (configured scales " << c.rmse << " m), scale " << b.lidar_scale << "\n";
  }
  // RMS over the drives. GNSS after loops: no worse than loops alone (x 1.10, the ablation's
  // tolerance); and better than with the configured scales.
  EXPECT_LT(with_joint, loops * 1.10 * 1.10);
  EXPECT_LT(with_joint, configured);
  EXPECT_GT(configured, loops);  // the fixes fill the slack the configured scales claim
}

}  // namespace
}  // namespace fusemap
