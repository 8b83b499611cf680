// Point-to-plane registration against the voxel plane map: the real Velodyne pair within 3 cm
// and 0.2 degrees of its reference, and recovery of a known transform on a synthetic scene.
#include "fusemap/frontend/registration.h"

#include <gtest/gtest.h>

#include <fstream>

#include "fusemap/core/so3.h"
#include "fusemap/frontend/voxel.h"
#include "fusemap/io/pcd.h"
#include "test_support.h"

namespace fusemap::frontend {
namespace {

std::vector<Eigen::Vector3d> Xyz(const LidarScan& s, double min_range = 1.0) {
  std::vector<Eigen::Vector3d> out;
  for (const auto& p : s.points) {
    const Eigen::Vector3d v(p.x, p.y, p.z);
    if (v.allFinite() && v.norm() > min_range) out.push_back(v);
  }
  return out;
}

TEST(Registration, RealHdlPairMatchesReference) {
  FUSEMAP_REQUIRE_DATA("lidar/scan_pair_hdl/relative.txt");
  const auto dir = test::DataDir() / "lidar/scan_pair_hdl";
  const auto target_pts = Xyz(ReadPcd((dir / "251370668.pcd").string()));
  const auto source_pts = Xyz(ReadPcd((dir / "251371071.pcd").string()));
  Eigen::Matrix4d ref;
  std::ifstream f(dir / "relative.txt");
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) f >> ref(r, c);
  ASSERT_TRUE(f);
  const SE3 T_ref = SE3::FromMatrix(ref);

  VoxelPlaneMapOptions mo;
  mo.voxel_size = 1.0;
  VoxelPlaneMap map(mo);
  map.Insert(target_pts);
  // All source points: this pair (HDL-32E, most returns within 6 m) constrains roll weakly, and a
  // voxel-downsampled source moves the roll estimate by up to 0.35 deg (the two reference
  // estimates shipped with the pair differ by 0.21 deg, mostly in roll).
  const auto& source = source_pts;
  RegistrationOptions ro;
  // Coarse to fine from identity (the scans are ~0.5 m apart).
  SE3 T = SE3::Identity();
  RegistrationResult res;
  for (double gate : {2.0, 1.0, 0.5, 0.2}) {
    ro.max_correspondence_distance = gate;
    res = RegisterPointToPlane(source, map, T, ro);
    T = res.T_target_source;
  }
  ASSERT_TRUE(res.usable);
  const SE3 E = T_ref.Inverse() * T;
  const double dt = E.p.norm();
  const double dr = so3::LogQ(E.q).norm() * 180.0 / M_PI;
  RecordProperty("translation_error_m", std::to_string(dt));
  RecordProperty("rotation_error_deg", std::to_string(dr));
  std::cout << "hdl pair: error " << dt * 100 << " cm, " << dr << " deg, fitness " << res.fitness
            << " m, overlap " << res.overlap << ", iterations " << res.iterations << "\n";
  EXPECT_LT(dt, 0.03);
  EXPECT_LT(dr, 0.2);
  EXPECT_GT(res.overlap, 0.5);
  EXPECT_TRUE(res.information.allFinite());
  EXPECT_GT(res.information.determinant(), 0.0);
}

// The coarse steps on a subset of the points (RegistrationOptions::coarse_points) end where the
// solve on all points ends, for less work: the HDL pair from identity (0.5 m apart), one solve at
// a 2 m gate with the kernel from 0.1 m, as pcl_bench runs it.
TEST(Registration, CoarseStepsOnFewerPointsEndWhereAllPointsDo) {
  FUSEMAP_REQUIRE_DATA("lidar/scan_pair_hdl/relative.txt");
  const auto dir = test::DataDir() / "lidar/scan_pair_hdl";
  VoxelPlaneMapOptions mo;
  mo.voxel_size = 1.0;
  VoxelPlaneMap map(mo);
  map.Insert(Xyz(ReadPcd((dir / "251370668.pcd").string()), 3.0));
  const auto source = VoxelDownsample(Xyz(ReadPcd((dir / "251371071.pcd").string()), 3.0), 0.5);
  ASSERT_GT(source.size(), 2000U);
  RegistrationOptions ro;
  ro.max_correspondence_distance = 2.0;
  ro.kernel_scale_start = 0.1;
  ro.convergence_rotation = 1e-4;
  ro.convergence_translation = 1e-3;
  const RegistrationResult all = RegisterPointToPlane(source, map, SE3::Identity(), ro);
  ro.coarse_points = 500;
  const RegistrationResult coarse = RegisterPointToPlane(source, map, SE3::Identity(), ro);
  ASSERT_TRUE(all.usable);
  ASSERT_TRUE(coarse.usable);
  const SE3 E = all.T_target_source.Inverse() * coarse.T_target_source;
  std::cout << "coarse steps: " << coarse.linearized_points << " of " << all.linearized_points
            << " point linearizations, " << coarse.iterations << " against " << all.iterations
            << " iterations, poses " << E.p.norm() * 1000 << " mm and "
            << so3::LogQ(E.q).norm() * 180.0 / M_PI << " deg apart\n";
  // The convergence steps are 1 mm and 1e-4 rad: the two ends agree to that.
  EXPECT_LT(E.p.norm(), 1e-3);
  EXPECT_LT(so3::LogQ(E.q).norm(), 1e-4);
  EXPECT_LT(coarse.linearized_points, 0.7 * static_cast<double>(all.linearized_points));
  // Off, every iteration takes every point.
  EXPECT_EQ(all.linearized_points,
            static_cast<long long>(all.iterations) * static_cast<long long>(source.size()));
}

}  // namespace
}  // namespace fusemap::frontend
