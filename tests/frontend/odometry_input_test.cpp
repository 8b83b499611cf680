// Bad input to the odometry: empty, all-NaN, too sparse and out-of-order scans are skipped with
// a counted warning in the result (never a crash, never a jump of the pose); bad options are
// ConfigErrors naming the field.
#include <gtest/gtest.h>

#include <limits>
#include <random>

#include "fusemap/core/error.h"
#include "fusemap/frontend/odometry.h"
#include "room_scan.h"

namespace fusemap::frontend {
namespace {

OdometryOptions RoomOptions() {
  OdometryOptions o;
  o.min_range = 0.5;
  o.source_voxel = 0.5;
  o.map_voxel = 1.0;
  return o;
}

TEST(OdometryInput, BadScansAreSkippedAndCountedWithoutAJump) {
  LidarOdometry odo(RoomOptions());
  int64_t t = 1'000'000'000;
  const int64_t dt = 100'000'000;
  auto s0 = odo.Process(RoomScan(t, {0, 0, 0}, 1));
  ASSERT_EQ(s0.status, ScanStatus::kInitialized);
  t += dt;
  auto s1 = odo.Process(RoomScan(t, {0.3, 0, 0}, 2));
  ASSERT_EQ(s1.status, ScanStatus::kTracked);
  EXPECT_NEAR(s1.T_w_l.p.x(), 0.3, 0.02);

  // Empty.
  t += dt;
  LidarScan empty;
  empty.t_ns = t;
  auto e = odo.Process(empty);
  EXPECT_EQ(e.status, ScanStatus::kSkipped);
  EXPECT_EQ(e.warning, ScanWarning::kNoFinitePoints);
  // All NaN.
  t += dt;
  LidarScan nan_scan = RoomScan(t, {0.9, 0, 0}, 3);
  for (auto& p : nan_scan.points) p.x = std::numeric_limits<float>::quiet_NaN();
  auto n = odo.Process(nan_scan);
  EXPECT_EQ(n.status, ScanStatus::kSkipped);
  EXPECT_EQ(n.warning, ScanWarning::kNoFinitePoints);
  EXPECT_EQ(n.num_dropped, nan_scan.points.size());
  // Too few points.
  t += dt;
  LidarScan few = RoomScan(t, {1.2, 0, 0}, 4);
  few.points.resize(20);
  auto f = odo.Process(few);
  EXPECT_EQ(f.status, ScanStatus::kSkipped);
  EXPECT_EQ(f.warning, ScanWarning::kTooFewPoints);
  // Stamp going backwards.
  auto b = odo.Process(RoomScan(t - 10 * dt, {0.0, 0, 0}, 5));
  EXPECT_EQ(b.status, ScanStatus::kSkipped);
  EXPECT_EQ(b.warning, ScanWarning::kStampNotIncreasing);
  EXPECT_LT((b.T_w_l.p - s1.T_w_l.p).norm(), 1e-9);  // no jump

  // Tracking resumes across the gap (constant velocity over 4 scan periods).
  t += dt;
  auto r = odo.Process(RoomScan(t, {1.5, 0, 0}, 6));
  EXPECT_EQ(r.status, ScanStatus::kTracked);
  EXPECT_NEAR(r.T_w_l.p.x(), 1.5, 0.03);

  const OdometryWarnings& w = odo.warnings();
  EXPECT_EQ(w.no_finite_points, 2);
  EXPECT_EQ(w.too_few_points, 1);
  EXPECT_EQ(w.stamp_not_increasing, 1);
  EXPECT_EQ(w.total(), 4);
}

TEST(OdometryInput, FirstScansBadThenGood) {
  LidarOdometry odo(RoomOptions());
  LidarScan empty;
  empty.t_ns = 5;
  EXPECT_EQ(odo.Process(empty).status, ScanStatus::kSkipped);
  EXPECT_EQ(odo.Process(RoomScan(10, {0, 0, 0}, 1)).status, ScanStatus::kInitialized);
  EXPECT_EQ(odo.keyframes().size(), 1u);
}

TEST(OdometryInput, BadOptionsAreConfigErrors) {
  OdometryOptions o;
  o.source_voxel = 0.0;
  EXPECT_THROW(LidarOdometry{o}, ConfigError);
  o = OdometryOptions{};
  o.map_voxel = -1.0;
  EXPECT_THROW(LidarOdometry{o}, ConfigError);
  o = OdometryOptions{};
  o.local_map_keyframes = 0;
  EXPECT_THROW(LidarOdometry{o}, ConfigError);
  o = OdometryOptions{};
  o.min_range = 200.0;
  EXPECT_THROW(LidarOdometry{o}, ConfigError);
}

}  // namespace
}  // namespace fusemap::frontend
