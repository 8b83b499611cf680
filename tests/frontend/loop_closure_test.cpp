// Scan Context and loop verification on real KITTI scans: a scan rotated in yaw matches itself
// with the right shift; a revisit whose estimate drifted by a few metres is found and corrected
// to the true relative pose; the same scan presented as a look-alike place far beyond the
// drift bound is rejected.
#include "fusemap/frontend/loop_closure.h"

#include <gtest/gtest.h>

#include "fusemap/core/error.h"
#include "fusemap/core/so3.h"
#include "fusemap/io/kitti_velodyne.h"
#include "test_support.h"

namespace fusemap::frontend {
namespace {

constexpr const char* kScans = "kitti/2011_09_26/2011_09_26_drive_0048_sync/velodyne_points/data";

std::vector<Eigen::Vector3d> LoadXyz(int i) {
  char name[32];
  std::snprintf(name, sizeof name, "/%010d.bin", i);
  const LidarScan s = ReadVelodyneBin((test::DataDir() / kScans).string() + name);
  std::vector<Eigen::Vector3d> out;
  for (const auto& p : s.points) {
    const Eigen::Vector3d v(p.x, p.y, p.z);
    if (v.norm() > 3.0) out.push_back(v);
  }
  return out;
}

std::string Why(const LoopCloser& c) {
  const LoopStats& s = c.stats();
  return "candidates " + std::to_string(s.candidates) + ", rejected: registration " +
         std::to_string(s.rejected_registration) + ", fitness " +
         std::to_string(s.rejected_fitness) + ", overlap " + std::to_string(s.rejected_overlap) +
         ", drift " + std::to_string(s.rejected_drift);
}

std::vector<Eigen::Vector3d> Transform(const SE3& T, const std::vector<Eigen::Vector3d>& pts) {
  std::vector<Eigen::Vector3d> out;
  out.reserve(pts.size());
  for (const auto& p : pts) out.push_back(T * p);
  return out;
}

TEST(ScanContext, RotatedScanMatchesWithItsYaw) {
  FUSEMAP_REQUIRE_DATA(kScans);
  const auto pts = LoadXyz(0);
  const double yaw = 60.0 * M_PI / 180.0;  // exactly 10 sectors of 6 deg
  // The query is the scan seen from a lidar yawed by `yaw`: p_query = R^-1 p.
  const SE3 T_q_c(Eigen::Quaterniond(Eigen::AngleAxisd(-yaw, Eigen::Vector3d::UnitZ())),
                  Eigen::Vector3d::Zero());
  const ScanContext c = MakeScanContext(pts);
  const ScanContext q = MakeScanContext(Transform(T_q_c, pts));
  const ScanContextMatch m = CompareScanContexts(q, c);
  EXPECT_LT(m.distance, 0.05);
  EXPECT_NEAR(m.yaw, yaw, 6.0 * M_PI / 180.0);
  // A different place (scan 21 is 17 m further on) is further away in descriptor distance.
  const ScanContextMatch other = CompareScanContexts(MakeScanContext(LoadXyz(21)), c);
  EXPECT_GT(other.distance, m.distance);
}

// Key frames 0..n-1 along a straight line, path lengths 10 m apart, then a revisit of frame 0.
struct Revisit {
  LoopCloser closer;
  std::vector<SE3> poses;
};

Revisit MakeRevisit(const SE3& T_true_0_to, const SE3& estimate_of_to) {
  LoopClosureOptions o;
  Revisit r{LoopCloser(o), {}};
  const auto scan0 = LoadXyz(0);
  const auto scan5 = LoadXyz(5);
  for (int i = 0; i < 8; ++i) {
    r.closer.AddKeyFrame(i, i == 0 ? scan0 : scan5, 10.0 * i);
    r.poses.push_back(SE3(Eigen::Quaterniond::Identity(), Eigen::Vector3d(0, 40.0 + 10.0 * i, 0)));
  }
  r.poses[0] = SE3();
  // The revisit: scan 0 seen from T_true_0_to, after 100 m of driving.
  r.closer.AddKeyFrame(8, Transform(T_true_0_to.Inverse(), scan0), 100.0);
  r.poses.push_back(estimate_of_to);
  return r;
}

TEST(LoopClosure, DriftedRevisitIsFoundAndCorrected) {
  FUSEMAP_REQUIRE_DATA(kScans);
  const SE3 T_true(so3::ExpQ(Eigen::Vector3d(0, 0, 0.2)), Eigen::Vector3d(1.0, -0.5, 0.0));
  // The estimate drifted 3 m and 3 deg from the truth.
  const SE3 estimate =
      T_true * SE3(so3::ExpQ(Eigen::Vector3d(0, 0, 0.05)), Eigen::Vector3d(2.0, 2.0, 0.3));
  Revisit r = MakeRevisit(T_true, estimate);
  const auto loops = r.closer.Detect(8, r.poses);
  ASSERT_EQ(loops.size(), 1u) << Why(r.closer);
  EXPECT_EQ(loops[0].from, 0);
  EXPECT_EQ(loops[0].to, 8);
  const SE3 E = T_true.Inverse() * loops[0].T_from_to;
  EXPECT_LT(E.p.norm(), 0.05);
  EXPECT_LT(so3::LogQ(E.q).norm(), 0.2 * M_PI / 180.0);
  EXPECT_GT(loops[0].information.determinant(), 0.0);
}

TEST(LoopClosure, LargeDriftFoundByScanContext) {
  FUSEMAP_REQUIRE_DATA(kScans);
  // Revisit with a 90 deg yaw and an estimate 12 m off: beyond the 10 m radius, within
  // 10 m + 3 % of 100 m.
  const SE3 T_true(so3::ExpQ(Eigen::Vector3d(0, 0, M_PI / 2)), Eigen::Vector3d(0.5, 0.0, 0.0));
  const SE3 estimate(T_true.q, T_true.p + Eigen::Vector3d(12.0, 0.0, 0.0));
  Revisit r = MakeRevisit(T_true, estimate);
  const auto loops = r.closer.Detect(8, r.poses);
  ASSERT_EQ(loops.size(), 1u) << Why(r.closer);
  EXPECT_EQ(loops[0].source, LoopSource::kScanContext);
  const SE3 E = T_true.Inverse() * loops[0].T_from_to;
  EXPECT_LT(E.p.norm(), 0.05);
  EXPECT_LT(so3::LogQ(E.q).norm(), 0.2 * M_PI / 180.0);
}

TEST(LoopClosure, LookAlikeBeyondTheDriftBoundIsRejected) {
  FUSEMAP_REQUIRE_DATA(kScans);
  // The same street geometry, but the estimate says we are 60 m away after 100 m of driving:
  // 3 % drift cannot explain it, so the perfect registration must not become an edge.
  const SE3 T_true(so3::ExpQ(Eigen::Vector3d(0, 0, 0.1)), Eigen::Vector3d(0.5, 0.0, 0.0));
  const SE3 estimate(T_true.q, T_true.p + Eigen::Vector3d(60.0, 0.0, 0.0));
  Revisit r = MakeRevisit(T_true, estimate);
  // Put the old frame 0 where a look-alike would be found by distance too: it is not.
  EXPECT_TRUE(r.closer.Detect(8, r.poses).empty());
}

}  // namespace
}  // namespace fusemap::frontend
