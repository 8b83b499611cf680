// The front end keeps going: the prediction follows an odometry prior when one is given, a drive
// with scans dropped (gaps of 1-3 s) resumes tracking after each gap, and a run of scans that
// cannot be registered starts a new local map (a counted segment) from which tracking goes on.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <random>

#include "fusemap/core/so3.h"
#include "fusemap/frontend/odometry.h"
#include "fusemap/io/kitti_raw.h"
#include "room_scan.h"
#include "test_support.h"

namespace fusemap::frontend {
namespace {

OdometryOptions RoomOptions() {
  OdometryOptions o;
  o.deskew = false;
  o.min_range = 0.5;
  return o;
}

TEST(OdometryRecovery, PredictionFollowsThePriorsMotion) {
  // The prior lives in a frame of its own (G): only its motion between scans matters.
  const SE3 G(Eigen::Quaterniond(Eigen::AngleAxisd(0.7, Eigen::Vector3d::UnitZ())),
              Eigen::Vector3d(5.0, -3.0, 1.0));
  const std::vector<double> x = {0.0, 0.3, 0.9, 1.0};  // not constant velocity
  LidarOdometry with(RoomOptions()), without(RoomOptions());
  for (size_t i = 0; i < x.size(); ++i) {
    const int64_t t = 1'000'000'000 + static_cast<int64_t>(i) * 100'000'000;
    const SE3 prior = G * SE3(Eigen::Quaterniond::Identity(), Eigen::Vector3d(x[i], 0.0, 0.0));
    const OdometryStep a = with.Process(RoomScan(t, {x[i], 0, 0}, 7 + i), {}, &prior);
    const OdometryStep b = without.Process(RoomScan(t, {x[i], 0, 0}, 7 + i));
    ASSERT_NE(a.status, ScanStatus::kSkipped) << i;
    if (i < 2) continue;
    // With the prior the prediction is the truth to the registration noise of the last scan;
    // constant velocity misses by the change of speed.
    const double err_with = std::abs(a.T_pred.p.x() - x[i]);
    const double err_without = std::abs(b.T_pred.p.x() - x[i]);
    EXPECT_LT(err_with, 0.03) << i;
    EXPECT_GT(err_without, 0.2) << i;
    EXPECT_NEAR(a.T_w_l.p.x(), x[i], 0.03) << i;
  }
}

TEST(OdometryRecovery, UnregistrableScansStartANewSegmentAndTrackingResumes) {
  OdometryOptions o = RoomOptions();
  LidarOdometry odo(o);
  int64_t t = 1'000'000'000;
  const int64_t dt = 100'000'000;
  ASSERT_EQ(odo.Process(RoomScan(t, {0, 0, 0}, 1)).status, ScanStatus::kInitialized);
  // Scans of scattered points: no plane of the map matches them.
  std::mt19937 rng(3);
  std::uniform_real_distribution<float> u(-30.f, 30.f);
  int new_segments = 0;
  for (int k = 0; k < o.max_failures_before_reset; ++k) {
    t += dt;
    LidarScan noise;
    noise.t_ns = noise.t_start_ns = noise.t_end_ns = t;
    for (int i = 0; i < 3000; ++i) noise.points.push_back({u(rng), u(rng), u(rng)});
    const OdometryStep s = odo.Process(noise);
    EXPECT_EQ(s.status, ScanStatus::kSkipped);
    if (s.warning == ScanWarning::kNewSegment) ++new_segments;
  }
  EXPECT_EQ(new_segments, 1);
  EXPECT_EQ(odo.warnings().segments, 2);
  EXPECT_EQ(odo.warnings().new_segment, 1);  // counted among the skipped scans
  EXPECT_EQ(odo.warnings().total(), o.max_failures_before_reset);
  // The new segment's map is the last scattered scan, which the room does not match either: at
  // most max_failures_before_reset room scans later the room is the map, and tracking goes on.
  int tracked = 0;
  const int room_scans = o.max_failures_before_reset + 4;
  for (int k = 0; k < room_scans; ++k) {
    t += dt;
    if (odo.Process(RoomScan(t, {0, 0, 0}, 20 + k)).status == ScanStatus::kTracked) ++tracked;
  }
  EXPECT_GE(tracked, room_scans - o.max_failures_before_reset);
  EXPECT_EQ(odo.warnings().segments, 3);
  EXPECT_EQ(odo.keyframes().back().segment, 2);
  EXPECT_LT(odo.keyframes().back().T_w_l.p.norm(), 0.05);  // placed at the prediction: no jump
}

// KITTI 0048 with scans removed (the drive lasts 2.2 s, so the gaps are 1.0 s and 0.5 s, 7 and
// 4 m of driving): every scan after a gap is tracked, and the final error stays near the full
// run's.
struct GapRun {
  int skipped = 0;
  double final_error = 0.0;
};

GapRun RunWithGaps(const std::vector<size_t>& dropped, bool retry) {
  const SensorLog log =
      ReadKittiRaw((test::DataDir() / "kitti/2011_09_26/2011_09_26_drive_0048_sync").string());
  OdometryOptions o;
  o.retry = retry;
  LidarOdometry odo(o);
  const SE3 T_b_l = log.extrinsics.T_b_l;
  const SE3 g0 = SE3(log.ground_truth.front().q, log.ground_truth.front().p) * T_b_l;
  GapRun r;
  SE3 last;
  for (size_t i = 0; i < log.scans.size(); ++i) {
    if (std::find(dropped.begin(), dropped.end(), i) != dropped.end()) continue;
    const OdometryStep s = odo.Process(log.LoadScan(i));
    if (s.status == ScanStatus::kSkipped) ++r.skipped;
    last = s.T_w_l;
  }
  const SE3 gN = SE3(log.ground_truth.back().q, log.ground_truth.back().p) * T_b_l;
  r.final_error = ((g0.Inverse() * gN).p - last.p).norm();
  return r;
}

TEST(OdometryRecovery, Kitti0048WithScansDroppedResumesAfterEachGap) {
  FUSEMAP_REQUIRE_DATA("kitti/2011_09_26/2011_09_26_drive_0048_sync");
  // A 1.0 s gap (scans 4-13 removed) and a 0.5 s one (16-20 removed) in the 2.2 s drive.
  std::vector<size_t> dropped;
  for (size_t i = 4; i <= 13; ++i) dropped.push_back(i);
  for (size_t i = 16; i <= 20; ++i) dropped.push_back(i);
  const GapRun full = RunWithGaps({}, true);
  const GapRun gaps = RunWithGaps(dropped, true);
  std::printf("0048 final error: every scan %.3f m, with gaps %.3f m (%d skipped)\n",
              full.final_error, gaps.final_error, gaps.skipped);
  EXPECT_EQ(gaps.skipped, 0);
  // Fewer scans register over longer baselines: within 0.3 m of the full run's error.
  EXPECT_LT(gaps.final_error, full.final_error + 0.3);
}

}  // namespace
}  // namespace fusemap::frontend
