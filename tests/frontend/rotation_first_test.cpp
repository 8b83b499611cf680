// The rotation-first solve. A rotation-only registration keeps the translation it started from
// and recovers the rotation. On the real hand-held Livox walk (a forward-only view whose lateral
// direction is weakly constrained, scans ~0.2 m and ~7 deg apart) the constant-velocity
// prediction is off mostly in rotation; the plain solve traded that error for lateral slides of
// 1-4 m, and the rotation-first check removes them: fewer steps that disagree with the peer's
// optimized poses by more than 0.5 m, and a smaller total of those disagreements.
#include <gtest/gtest.h>

#include <cstdio>
#include <fstream>
#include <random>
#include <string>
#include <vector>

#include "fusemap/core/so3.h"
#include "fusemap/frontend/odometry.h"
#include "fusemap/frontend/registration.h"
#include "fusemap/io/pcd.h"
#include "fusemap/io/trajectory_io.h"
#include "test_support.h"

namespace fusemap::frontend {
namespace {

// A box room 20 x 16 x 6 m with a pillar, as points in the room's frame.
std::vector<Eigen::Vector3d> Room(uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::vector<Eigen::Vector3d> pts;
  for (int i = 0; i < 3000; ++i) {
    pts.emplace_back(10.0 * u(rng), 8.0 * u(rng), -2.0);
    pts.emplace_back(10.0, 8.0 * u(rng), 1.0 + 3.0 * u(rng));
    pts.emplace_back(-10.0, 8.0 * u(rng), 1.0 + 3.0 * u(rng));
    pts.emplace_back(10.0 * u(rng), 8.0, 1.0 + 3.0 * u(rng));
    pts.emplace_back(10.0 * u(rng), -8.0, 1.0 + 3.0 * u(rng));
    pts.emplace_back(4.0 + 0.5 * u(rng), 3.0, 1.0 + 3.0 * u(rng));
  }
  return pts;
}

TEST(RotationFirst, RotationOnlyKeepsTheTranslationAndFindsTheRotation) {
  VoxelPlaneMap map;
  map.Insert(Room(1));
  // The sensor at T_true; the scan's points in the sensor frame.
  const SE3 T_true(so3::ExpQ(Eigen::Vector3d(0.0, 0.0, 6.0 * M_PI / 180.0)),
                   Eigen::Vector3d(0.3, -0.2, 0.0));
  std::vector<Eigen::Vector3d> scan;
  for (const Eigen::Vector3d& p : Room(2)) scan.push_back(T_true.Inverse() * p);
  const SE3 T0(Eigen::Quaterniond::Identity(), T_true.p);  // right translation, rotation off
  RegistrationOptions ro;
  ro.max_correspondence_distance = 2.0;
  ro.rotation_only = true;
  const RegistrationResult r = RegisterPointToPlane(scan, map, T0, ro);
  ASSERT_TRUE(r.usable);
  EXPECT_EQ((r.T_target_source.p - T0.p).norm(), 0.0);
  EXPECT_LT(so3::LogQ(T_true.q.conjugate() * r.T_target_source.q).norm(), 0.1 * M_PI / 180.0);
}

struct WalkErrors {
  int used = 0;
  int over = 0;         // steps that disagree with the peer by more than 0.5 m
  double sum_over = 0;  // [m] their summed disagreement
};

std::vector<SE3> KittiPoses(const std::string& path) {
  std::vector<SE3> out;
  for (const Eigen::Matrix4d& m : ReadKittiTrajectory(path).T_w_b) {
    out.emplace_back(Eigen::Quaterniond(Eigen::Matrix3d(m.topLeftCorner<3, 3>())).normalized(),
                     Eigen::Vector3d(m.topRightCorner<3, 1>()));
  }
  return out;
}

WalkErrors RunWalk(const std::vector<LidarScan>& scans, const std::vector<SE3>& peer,
                   double rotation_first_distance) {
  OdometryOptions o;
  o.deskew = false;
  o.keep_keyframe_points = false;
  o.rotation_first_distance = rotation_first_distance;
  LidarOdometry odo(o);
  WalkErrors e;
  SE3 last_est, last_peer;
  bool have_last = false;
  for (size_t i = 0; i < scans.size(); ++i) {
    const OdometryStep s = odo.Process(scans[i]);
    if (s.status == ScanStatus::kSkipped) continue;
    ++e.used;
    if (have_last) {
      const SE3 d = (last_peer.Inverse() * peer[i]).Inverse() * (last_est.Inverse() * s.T_w_l);
      if (d.p.norm() > 0.5) {
        ++e.over;
        e.sum_over += d.p.norm();
      }
    }
    last_est = s.T_w_l;
    last_peer = peer[i];
    have_last = true;
  }
  return e;
}

TEST(RotationFirst, LivoxWalkWithoutLateralSlides) {
  FUSEMAP_REQUIRE_DATA("real/livox_hku1_loop/optimized_poses.txt");
  const std::filesystem::path dir = test::DataDir() / "real/livox_hku1_loop";
  const std::vector<SE3> peer = KittiPoses((dir / "optimized_poses.txt").string());
  std::vector<LidarScan> scans(peer.size());
  std::ifstream times(dir / "times.txt");
  for (size_t i = 0; i < scans.size(); ++i) {
    double t = 0.0;
    ASSERT_TRUE(times >> t);
    char name[32];
    std::snprintf(name, sizeof(name), "Scans/%06zu.pcd", i);
    scans[i] = ReadPcd((dir / name).string());
    scans[i].t_ns = scans[i].t_start_ns = scans[i].t_end_ns = std::llround(t * 1e9);
  }
  const WalkErrors with = RunWalk(scans, peer, 0.3);
  const WalkErrors without = RunWalk(scans, peer, 0.0);
  RecordProperty("with_over", with.over);
  RecordProperty("without_over", without.over);
  // Measured: no such step with the check, 40 without; every scan is used with it (314).
  EXPECT_GE(with.used, without.used);
  EXPECT_LE(4 * with.over, without.over);
  EXPECT_LT(4.0 * with.sum_over, without.sum_over);
}

}  // namespace
}  // namespace fusemap::frontend
