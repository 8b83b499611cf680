// Degeneracy-aware registration on a synthetic corridor: walls and floor leave the translation
// along the corridor unconstrained, and a small object that moved between map and scan is the
// only thing pulling on it. With the handling the pose keeps the prediction along the corridor
// and the information there is nothing; without it the pose follows the moved object.
#include <gtest/gtest.h>

#include <random>

#include "fusemap/core/error.h"
#include "fusemap/frontend/odometry.h"
#include "fusemap/frontend/registration.h"

namespace fusemap::frontend {
namespace {

// Corridor along x: walls y = +-2, floor z = -1, a 1 m x 1 m face (normal x) at x = box_x.
std::vector<Eigen::Vector3d> Corridor(double box_x, uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::normal_distribution<double> noise(0.0, 0.01);
  std::vector<Eigen::Vector3d> pts;
  for (int i = 0; i < 3000; ++i) {
    const double x = -15.0 + 30.0 * u(rng);
    pts.emplace_back(x, (i % 2 ? 2.0 : -2.0) + noise(rng), -1.0 + 3.0 * u(rng));
    pts.emplace_back(-15.0 + 30.0 * u(rng), -2.0 + 4.0 * u(rng), -1.0 + noise(rng));
  }
  for (int i = 0; i < 60; ++i) {
    pts.emplace_back(box_x + noise(rng), -0.5 + u(rng), -0.5 + u(rng));
  }
  return pts;
}

struct Outcome {
  RegistrationResult result;
  SE3 T_pred;
};

Outcome RegisterCorridor(double degeneracy_threshold) {
  VoxelPlaneMapOptions mo;
  mo.voxel_size = 1.0;
  VoxelPlaneMap map(mo);
  map.Insert(Corridor(8.0, 1));
  // The scan is taken at the map origin, but the object has moved 0.6 m along the corridor.
  const std::vector<Eigen::Vector3d> scan = Corridor(8.6, 2);
  Outcome out;
  out.T_pred = SE3(Eigen::Quaterniond::Identity(), Eigen::Vector3d(0.2, 0.15, -0.1));
  RegistrationOptions ro;
  ro.max_correspondence_distance = 1.0;
  ro.degeneracy_threshold = degeneracy_threshold;
  out.result = RegisterPointToPlane(scan, map, out.T_pred, ro);
  return out;
}

TEST(Degeneracy, CorridorKeepsPredictionAlongTheUnconstrainedAxis) {
  const Outcome with = RegisterCorridor(0.01);
  const Outcome without = RegisterCorridor(0.0);
  ASSERT_TRUE(with.result.usable);
  ASSERT_TRUE(without.result.usable);
  // Without the handling the object pulls the scan 0.6 m - 0.2 m along the corridor.
  const double slide_without = without.result.T_target_source.p.x() - without.T_pred.p.x();
  const double slide_with = with.result.T_target_source.p.x() - with.T_pred.p.x();
  EXPECT_GT(std::abs(slide_without), 0.3);
  EXPECT_LT(std::abs(slide_with), 0.01);
  // The constrained directions converge the same either way (to the truth, 0).
  EXPECT_LT(std::abs(with.result.T_target_source.p.y()), 0.01);
  EXPECT_LT(std::abs(with.result.T_target_source.p.z()), 0.01);
  EXPECT_LT(std::abs(without.result.T_target_source.p.y()), 0.01);

  // Exactly one direction is reported, and it is the corridor axis.
  ASSERT_EQ(with.result.num_degenerate, 1);
  EXPECT_EQ(without.result.num_degenerate, 0);
  const Eigen::Matrix<double, 6, 1> axis = with.result.degenerate_directions.col(0);
  EXPECT_GT(std::abs(axis[0]), 0.99);

  // The information says nothing along the corridor with the handling (below 1e-4 of the
  // lateral one); without, the moved object alone claims a confident x.
  const Matrix6d& I_with = with.result.information;
  const Matrix6d& I_without = without.result.information;
  EXPECT_LT(I_with(0, 0), 1e-4 * I_with(1, 1));
  EXPECT_GT(I_without(0, 0), 1e-3 * I_without(1, 1));
  // What a prediction of 0.5 m adds there: 1 / 0.5^2 along x, nothing across.
  const Matrix6d I_pred = DegenerateInformation(with.result, 0.5);
  EXPECT_NEAR(I_pred(0, 0), 4.0, 0.1);
  EXPECT_NEAR(I_pred(1, 1), 0.0, 0.05);
}

TEST(Degeneracy, NegativeThresholdIsAConfigError) {
  OdometryOptions o;
  o.degeneracy_threshold = -0.1;
  EXPECT_THROW(LidarOdometry odo(o), ConfigError);
}

}  // namespace
}  // namespace fusemap::frontend
