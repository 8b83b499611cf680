// Map sharpness: two scans of the same walls placed by the true poses give thinner voxels than
// the same scans placed by poses that are off by a few centimetres and a degree.
#include "fusemap/eval/map_sharpness.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "fusemap/core/error.h"
#include "fusemap/core/so3.h"

namespace fusemap::eval {
namespace {

// Points on the floor z = 0 and the wall x = 6 of the world, seen from the sensor at T_w_s.
std::vector<Eigen::Vector3d> Scan(const SE3& T_w_s, uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::vector<Eigen::Vector3d> pts;
  const SE3 T_s_w = T_w_s.Inverse();
  for (int i = 0; i < 20000; ++i) {
    pts.push_back(T_s_w * Eigen::Vector3d(6.0 * u(rng), -4.0 + 8.0 * u(rng), 0.0));
    pts.push_back(T_s_w * Eigen::Vector3d(6.0, -4.0 + 8.0 * u(rng), 3.0 * u(rng)));
  }
  return pts;
}

TEST(MapSharpness, TruePosesGiveAThinnerMapThanPerturbedOnes) {
  const SE3 a(Eigen::Quaterniond::Identity(), Eigen::Vector3d(0.0, 0.0, 1.0));
  const SE3 b(so3::ExpQ(Eigen::Vector3d(0.0, 0.0, 0.3)), Eigen::Vector3d(1.0, 0.5, 1.0));
  const std::vector<std::vector<Eigen::Vector3d>> clouds = {Scan(a, 1), Scan(b, 2)};
  const SE3 b_off =
      b * SE3(so3::ExpQ(Eigen::Vector3d(0.0, 0.02, 0.0)), Eigen::Vector3d(0.05, 0.0, 0.05));
  const MapSharpness truth = ComputeMapSharpness(clouds, {a, b});
  const MapSharpness off = ComputeMapSharpness(clouds, {a, b_off});
  EXPECT_GT(truth.voxels, 100u);
  EXPECT_EQ(truth.points, 80000u);
  // Exact planes but for the voxels along the floor-wall edge; 5 cm off doubles the floor.
  EXPECT_LT(truth.mean_thickness, 0.005);
  EXPECT_GT(off.mean_thickness, 4.0 * truth.mean_thickness);
}

// One cloud at a time, the points placed by the caller, gives the same figures bit for bit.
TEST(MapSharpness, TheAccumulatorGivesTheSameFigures) {
  const SE3 a(Eigen::Quaterniond::Identity(), Eigen::Vector3d(0.0, 0.0, 1.0));
  const SE3 b(so3::ExpQ(Eigen::Vector3d(0.0, 0.0, 0.3)), Eigen::Vector3d(1.0, 0.5, 1.0));
  const std::vector<std::vector<Eigen::Vector3d>> clouds = {Scan(a, 3), Scan(b, 4)};
  const std::vector<SE3> poses = {a, b};
  const MapSharpness whole = ComputeMapSharpness(clouds, poses);
  MapSharpnessAccumulator acc;
  for (size_t i = 0; i < clouds.size(); ++i) {
    const Eigen::Matrix3d R = poses[i].R();
    for (const Eigen::Vector3d& p : clouds[i]) acc.Add(R * p + poses[i].p);
  }
  acc.Add(Eigen::Vector3d(std::nan(""), 0.0, 0.0));  // skipped
  const MapSharpness parts = acc.Result();
  EXPECT_EQ(parts.mean_thickness, whole.mean_thickness);
  EXPECT_EQ(parts.median_thickness, whole.median_thickness);
  EXPECT_EQ(parts.voxels, whole.voxels);
  EXPECT_EQ(parts.points, whole.points);
  MapSharpnessOptions o;
  o.min_points = 3;
  EXPECT_THROW(MapSharpnessAccumulator{o}, ConfigError);
}

TEST(MapSharpness, MismatchedInputsAndBadOptionsThrow) {
  EXPECT_THROW(ComputeMapSharpness({{}}, {}), Error);
  MapSharpnessOptions o;
  o.voxel_size = 0.0;
  EXPECT_THROW(ComputeMapSharpness({}, {}, o), ConfigError);
  EXPECT_EQ(ComputeMapSharpness({}, {}).voxels, 0u);
}

}  // namespace
}  // namespace fusemap::eval
