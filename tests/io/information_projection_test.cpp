// Information matrices that are not positive definite: projected (eigenvalues clamped at
// kInformationEigenvalueFloor of the largest), counted by the g2o reader, refused when strict.
#include "fusemap/core/information_projection.h"

#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <cmath>
#include <random>
#include <sstream>

#include "fusemap/core/error.h"
#include "fusemap/io/g2o.h"

namespace fusemap {
namespace {

Matrix6d WithEigenvalues(const Vector6d& lambda) {
  // A fixed rotation of the axes (the same on every call), so the matrix is not diagonal.
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  Matrix6d A;
  for (int k = 0; k < 36; ++k) A(k / 6, k % 6) = u(rng);
  const Eigen::HouseholderQR<Matrix6d> qr(A);
  const Matrix6d Q = qr.householderQ();
  return Q * lambda.asDiagonal() * Q.transpose();
}

TEST(InformationProjection, NegativeEigenvalueIsClampedAtTheFloor) {
  Vector6d lambda;
  lambda << 100.0, 50.0, 20.0, 10.0, 5.0, -3.0;
  Matrix6d info = WithEigenvalues(lambda);
  ASSERT_EQ(ProjectInformation(info), InformationCheck::kProjected);
  Vector6d got = Eigen::SelfAdjointEigenSolver<Matrix6d>(info).eigenvalues();  // ascending
  Vector6d want;
  want << kInformationEigenvalueFloor * 100.0, 5.0, 10.0, 20.0, 50.0, 100.0;
  for (int k = 0; k < 6; ++k) EXPECT_NEAR(got[k], want[k], 1e-9 * 100.0) << k;
  // The positive part is kept: the projection differs from the input only along the negative
  // eigenvector.
  const Matrix6d before = WithEigenvalues(lambda);
  EXPECT_NEAR((info - before).norm(), 3.0 + kInformationEigenvalueFloor * 100.0, 1e-9);
}

TEST(InformationProjection, PositiveDefiniteIsLeftAlone) {
  Vector6d lambda;
  lambda << 1.0, 2.0, 3.0, 4.0, 5.0, 1e-9;  // below the floor, but positive definite
  Matrix6d info = WithEigenvalues(lambda);
  const Matrix6d before = info;
  EXPECT_EQ(ProjectInformation(info), InformationCheck::kPositiveDefinite);
  EXPECT_EQ(info, before);
}

TEST(InformationProjection, NoPositiveEigenvalueIsUnusable) {
  Matrix6d info = -Matrix6d::Identity();
  EXPECT_EQ(ProjectInformation(info), InformationCheck::kUnusable);
  Matrix6d nan = Matrix6d::Identity();
  nan(2, 2) = std::nan("");
  EXPECT_EQ(ProjectInformation(nan), InformationCheck::kUnusable);
}

const char* kGraph =
    "VERTEX_SE3:QUAT 0 0 0 0 0 0 0 1\n"
    "VERTEX_SE3:QUAT 1 1 0 0 0 0 0 1\n"
    "VERTEX_SE3:QUAT 2 2 0 0 0 0 0 1\n"
    "EDGE_SE3:QUAT 0 1 1 0 0 0 0 0 1 1 0 0 0 0 0 1 0 0 0 0 1 0 0 0 4 0 0 4 0 4\n"
    // indefinite rotation block (as in cubicle): 10, 10 on the diagonal, 80 off it
    "EDGE_SE3:QUAT 1 2 1 0 0 0 0 0 1 1 0 0 0 0 0 1 0 0 0 0 1 0 0 0 10 80 0 10 0 4\n";

TEST(InformationProjection, ReaderProjectsAndCountsOrRefusesWhenStrict) {
  std::istringstream in(kGraph);
  const PoseGraph g = ParseG2o(in, "test.g2o");
  EXPECT_EQ(g.projected_information, 1);
  ASSERT_EQ(g.projected_information_lines.size(), 1u);
  EXPECT_EQ(g.projected_information_lines[0], 5);
  EXPECT_FALSE(g.edges[0].information_projected);
  EXPECT_TRUE(g.edges[1].information_projected);
  EXPECT_GT(Eigen::SelfAdjointEigenSolver<Matrix6d>(g.edges[1].information).eigenvalues()[0], 0.0);
  // The edge's largest eigenvalue (90) survives the projection.
  EXPECT_NEAR(Eigen::SelfAdjointEigenSolver<Matrix6d>(g.edges[1].information).eigenvalues()[5],
              90.0, 1e-9);

  std::istringstream strict_in(kGraph);
  G2oReadOptions strict;
  strict.strict_information = true;
  try {
    ParseG2o(strict_in, "test.g2o", strict);
    FAIL() << "strict reading accepted a matrix that is not positive definite";
  } catch (const InputError& e) {
    EXPECT_EQ(e.line(), 5);
    EXPECT_NE(e.reason().find("not positive definite"), std::string::npos) << e.reason();
  }
}

TEST(InformationProjection, ReaderRefusesAMatrixWithoutPositiveEigenvalue) {
  std::istringstream in(
      "VERTEX_SE3:QUAT 0 0 0 0 0 0 0 1\nVERTEX_SE3:QUAT 1 1 0 0 0 0 0 1\n"
      "EDGE_SE3:QUAT 0 1 1 0 0 0 0 0 1 -1 0 0 0 0 0 -1 0 0 0 0 -1 0 0 0 -4 0 0 -4 0 -4\n");
  EXPECT_THROW(ParseG2o(in, "test.g2o"), InputError);
}

}  // namespace
}  // namespace fusemap
