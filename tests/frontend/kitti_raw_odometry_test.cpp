// Lidar odometry on the 22 real scans of KITTI raw 2011_09_26_drive_0048 against the OXTS
// ground truth (carried to the lidar by calib_imu_to_velo): final position error <= 1.5 % of
// the distance driven, per-frame relative errors reported KITTI-style (% and deg/m).
#include <gtest/gtest.h>

#include <cstdio>

#include "fusemap/core/so3.h"
#include "fusemap/frontend/odometry.h"
#include "fusemap/io/kitti_raw.h"
#include "test_support.h"

namespace fusemap::frontend {
namespace {

constexpr const char* kDrive = "kitti/2011_09_26/2011_09_26_drive_0048_sync";

struct DriveErrors {
  double distance = 0.0;     // driven, from the ground truth [m]
  double final_error = 0.0;  // |p_est - p_gt| at the last scan [m]
  double mean_rel_trans_pct = 0.0;
  double mean_rel_rot_deg_per_m = 0.0;
  double mean_fitness = 0.0;  // registration RMS point-to-plane distance [m]
  int skipped = 0;
  Eigen::Vector3d gyro_bias = Eigen::Vector3d::Zero();  // the front end's at the end [rad/s]
};

// gyro_offset is added to every gyro sample (a bias the OXTS does not have).
DriveErrors RunDrive(OdometryOptions opt, bool verbose,
                     const Eigen::Vector3d& gyro_offset = Eigen::Vector3d::Zero()) {
  const SensorLog log = ReadKittiRaw((test::DataDir() / kDrive).string());
  opt.T_b_l = log.extrinsics.T_b_l;
  EXPECT_EQ(log.scans.size(), 22u);
  EXPECT_EQ(log.ground_truth.size(), log.scans.size());
  const SE3 T_b_l = log.extrinsics.T_b_l;
  LidarOdometry odo(opt);
  std::vector<SE3> est, gt;
  DriveErrors e;
  for (size_t i = 0; i < log.scans.size(); ++i) {
    // The IMU samples around this scan (OXTS, 10 Hz), for the runs with use_imu.
    std::vector<ImuSample> imu;
    for (const ImuSample& m : log.imu) {
      if (m.t_ns >= log.scans[i].t_ns - 200'000'000 && m.t_ns <= log.scans[i].t_ns + 100'000'000) {
        imu.push_back(m);
        imu.back().gyro += gyro_offset;
      }
    }
    const OdometryStep s = odo.Process(log.LoadScan(i), imu);
    if (s.status == ScanStatus::kSkipped) ++e.skipped;
    if (s.status == ScanStatus::kTracked) {
      e.mean_fitness += s.registration.fitness / static_cast<double>(log.scans.size() - 1);
    }
    est.push_back(s.T_w_l);
    const StampedPose& g = log.ground_truth[i];
    EXPECT_EQ(g.t_ns, log.scans[i].t_ns);
    gt.push_back(SE3(g.q, g.p) * T_b_l);
  }
  const SE3 gt0_inv = gt[0].Inverse();
  for (auto& g : gt) g = gt0_inv * g;
  for (size_t i = 1; i < gt.size(); ++i) {
    const SE3 rel_gt = gt[i - 1].Inverse() * gt[i];
    const SE3 rel_est = est[i - 1].Inverse() * est[i];
    const SE3 err = rel_gt.Inverse() * rel_est;
    const double len = rel_gt.p.norm();
    e.distance += len;
    const double tp = 100.0 * err.p.norm() / len;
    const double rd = so3::LogQ(err.q).norm() * 180.0 / M_PI / len;
    e.mean_rel_trans_pct += tp / static_cast<double>(gt.size() - 1);
    e.mean_rel_rot_deg_per_m += rd / static_cast<double>(gt.size() - 1);
    if (verbose)
      std::printf("frame %2zu: step %.3f m, rel err %.3f %% %.5f deg/m\n", i, len, tp, rd);
  }
  e.final_error = (est.back().p - gt.back().p).norm();
  e.gyro_bias = odo.gyro_bias();
  return e;
}

TEST(KittiOdometry, Drive0048FinalErrorWithinOnePointFivePercent) {
  FUSEMAP_REQUIRE_DATA(kDrive);
  const DriveErrors e = RunDrive(OdometryOptions{}, true);
  std::printf("0048: %.2f m driven, final error %.3f m = %.3f %%, mean rel %.3f %% %.5f deg/m\n",
              e.distance, e.final_error, 100.0 * e.final_error / e.distance, e.mean_rel_trans_pct,
              e.mean_rel_rot_deg_per_m);
  EXPECT_EQ(e.skipped, 0);
  EXPECT_LT(e.final_error, 0.015 * e.distance);
}

TEST(KittiOdometry, Drive0048WithImuRotation) {
  FUSEMAP_REQUIRE_DATA(kDrive);
  OdometryOptions opt;
  opt.use_imu = true;
  const DriveErrors e = RunDrive(opt, false);
  std::printf("0048 with IMU rotation: final error %.3f m = %.3f %%\n", e.final_error,
              100.0 * e.final_error / e.distance);
  EXPECT_EQ(e.skipped, 0);
  EXPECT_LT(e.final_error, 0.015 * e.distance);
}

// A deskew variant `opt` on the real drive: no scan skipped, the final error within 1.5 % of the
// distance, and no farther from the ground truth than the constant-velocity deskew (the default
// options) within 10 %.
void ExpectDeskewNoFartherThanConstantVelocity(const OdometryOptions& opt, const char* what) {
  const DriveErrors e = RunDrive(opt, false);
  const DriveErrors e_cv = RunDrive(OdometryOptions{}, false);
  std::printf("0048 %s: final error %.3f m = %.3f %% (constant velocity %.3f m)\n", what,
              e.final_error, 100.0 * e.final_error / e.distance, e_cv.final_error);
  EXPECT_EQ(e.skipped, 0);
  EXPECT_LT(e.final_error, 0.015 * e.distance);
  EXPECT_LT(e.final_error, 1.10 * e_cv.final_error);
}

// The gyro for the deskew alone (the prediction constant velocity) keeps the accuracy of the runs
// above (the sync data's OXTS is 10 Hz, so each sweep sees one or two gyro packets).
TEST(KittiOdometry, Drive0048WithImuDeskewOnly) {
  FUSEMAP_REQUIRE_DATA(kDrive);
  OdometryOptions opt;
  opt.use_imu_for_deskew = true;
  ExpectDeskewNoFartherThanConstantVelocity(opt, "with the gyro for the deskew");
}

// The re-deskew with each scan's own step (deskew_iterations, no IMU).
TEST(KittiOdometry, Drive0048WithRedeskew) {
  FUSEMAP_REQUIRE_DATA(kDrive);
  OdometryOptions opt;
  opt.deskew_iterations = 1;
  ExpectDeskewNoFartherThanConstantVelocity(opt, "deskewed again with each scan's step");
}

// The gyro's bias estimated by the front end (estimate_gyro_bias): with 0.02 rad/s (1.1 deg/s)
// added to the OXTS gyro about its x and vertical axes, the estimate moves by the added bias
// within 10 % of it against the same run without it (measured 0.0200 of 0.0200 on both axes),
// and the drive ends no farther than without the offset, within 10 % (0.246 m both). The final
// error of these 22 scans does not tell a bent deskew from a straight one: with the offset and
// no estimate it ends 0.240 m off, with 0.1 rad/s 0.217 m, so it is not compared.
TEST(KittiOdometry, Drive0048GyroBiasEstimatedFromTheScans) {
  FUSEMAP_REQUIRE_DATA(kDrive);
  OdometryOptions opt;
  opt.use_imu_for_deskew = true;
  opt.estimate_gyro_bias = true;
  const Eigen::Vector3d offset(0.02, 0.0, 0.02);
  const DriveErrors clean = RunDrive(opt, false);
  const DriveErrors biased = RunDrive(opt, false, offset);
  OdometryOptions fixed = opt;
  fixed.estimate_gyro_bias = false;
  const DriveErrors unestimated = RunDrive(fixed, false, offset);
  const Eigen::Vector3d moved = biased.gyro_bias - clean.gyro_bias;
  std::printf(
      "0048, gyro offset (%.3f %.3f %.3f) rad/s: estimate moved by (%.4f %.4f %.4f); final "
      "error %.3f m (without the offset %.3f m, the offset not estimated %.3f m)\n",
      offset.x(), offset.y(), offset.z(), moved.x(), moved.y(), moved.z(), biased.final_error,
      clean.final_error, unestimated.final_error);
  EXPECT_LT((moved - offset).norm(), 0.10 * offset.norm());
  EXPECT_EQ(biased.skipped, 0);
  EXPECT_LT(biased.final_error, 1.10 * clean.final_error);
}

// The azimuth time model, checked with the data: deskewed with the clockwise model (HDL-64E,
// stamp facing forward) the drive ends closer to the ground truth than not deskewed or deskewed
// with the opposite spin. (Per-frame relative errors cannot decide it: the OXTS poses of the
// sync data are the packets nearest each scan, 10 ms apart = 7.5 cm at this speed; and the
// inlier RMS hardly moves.)
TEST(KittiOdometry, Drive0048ClockwiseDeskewBeatsNoneAndCounterClockwise) {
  FUSEMAP_REQUIRE_DATA(kDrive);
  OdometryOptions cw, off, ccw;
  off.deskew = false;
  ccw.clockwise = false;
  const DriveErrors e_cw = RunDrive(cw, false);
  const DriveErrors e_off = RunDrive(off, false);
  const DriveErrors e_ccw = RunDrive(ccw, false);
  std::printf("final error: clockwise %.3f m, no deskew %.3f m, counter-clockwise %.3f m\n",
              e_cw.final_error, e_off.final_error, e_ccw.final_error);
  std::printf("mean fitness: clockwise %.4f m, no deskew %.4f m, counter-clockwise %.4f m\n",
              e_cw.mean_fitness, e_off.mean_fitness, e_ccw.mean_fitness);
  EXPECT_LT(e_cw.final_error, e_off.final_error);
  EXPECT_LT(e_cw.final_error, e_ccw.final_error);
}

}  // namespace
}  // namespace fusemap::frontend
