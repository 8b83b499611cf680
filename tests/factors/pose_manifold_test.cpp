#include "fusemap/factors/pose_manifold.h"

#include <ceres/manifold_test_utils.h>
#include <gtest/gtest.h>

#include <random>

#include "fusemap/core/so3.h"
#include "test_support.h"

namespace fusemap {
namespace {

using Eigen::Vector3d;

TEST(PoseManifold, SatisfiesCeresManifoldInvariants) {
  using namespace ceres;  // the invariant macros name ceres::Vector and helpers unqualified
  const PoseManifold manifold;
  std::mt19937 rng(3);
  std::normal_distribution<double> n(0.0, 1.0);
  for (int trial = 0; trial < 20; ++trial) {
    Vector x(7);
    PoseToArray(SE3(so3::ExpQ(Vector3d(n(rng), n(rng), n(rng))), Vector3d(n(rng), n(rng), n(rng))),
                x.data());
    Vector delta(6);
    for (int k = 0; k < 6; ++k) delta[k] = 0.3 * n(rng);
    Vector y(7);
    manifold.Plus(x.data(), delta.data(), y.data());
    EXPECT_THAT_MANIFOLD_INVARIANTS_HOLD(manifold, x, delta, y, 1e-10);
  }
}

TEST(PoseManifold, PlusIsTheRightPerturbationOfMathMd) {
  const SE3 T(so3::ExpQ(Vector3d(0.5, -0.3, 1.0)), Vector3d(1, 2, 3));
  double x[7], y[7];
  PoseToArray(T, x);
  const double d[6] = {0.1, -0.2, 0.3, 0.02, 0.01, -0.03};
  PoseManifold().Plus(x, d, y);
  const SE3 Ty = PoseFromArray(y);
  EXPECT_LT((Ty.p - (T.p + Vector3d(0.1, -0.2, 0.3))).norm(), 1e-15);
  EXPECT_LT((Ty.R() - T.R() * so3::Exp(Vector3d(0.02, 0.01, -0.03))).norm(), 1e-14);
}

TEST(PoseManifold, AmbientFromTangentRecoversTheTangentJacobian) {
  double x[7];
  PoseToArray(SE3(so3::ExpQ(Vector3d(-1.0, 0.4, 2.0)), Vector3d(0, 1, 0)), x);
  Eigen::Matrix<double, 2, 6> J_t;
  J_t << 1, 2, 3, 4, 5, 6, -1, 0.5, 0.2, -3, 2, 1;
  double J_amb[14];
  AmbientFromTangent<2>(J_t, x, J_amb);
  double P[42];
  PoseManifold().PlusJacobian(x, P);
  const Eigen::Matrix<double, 2, 6> back =
      Eigen::Map<Eigen::Matrix<double, 2, 7, Eigen::RowMajor>>(J_amb) *
      Eigen::Map<Eigen::Matrix<double, 7, 6, Eigen::RowMajor>>(P);
  EXPECT_LT((back - J_t).cwiseAbs().maxCoeff(), 1e-14);
}

}  // namespace
}  // namespace fusemap
