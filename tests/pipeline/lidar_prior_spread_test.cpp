// LidarPriorSpread: the lidar odometry factor's step loses the mean disagreement with the prior's
// steps, and the disagreement's second moment is added to its covariance at the back end's scale.
#include <gtest/gtest.h>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <cmath>

#include "fusemap/core/so3.h"
#include "odometry_prior.h"

namespace fusemap::pipeline {
namespace {

Matrix6d RegistrationInformation() {
  // A registration constraining translation to ~1 cm and rotation to ~0.01 rad, correlated.
  Matrix6d a = Matrix6d::Identity();
  a.diagonal() << 1e4, 2e4, 4e4, 1e4, 5e3, 2e4;
  a(0, 4) = a(4, 0) = 2e3;
  return a;
}

SE3 Step(double x, double pitch) {
  return SE3(so3::ExpQ(Eigen::Vector3d(0.0, pitch, 0.0)), Eigen::Vector3d(x, 0.0, 0.0));
}

TEST(LidarPriorSpread, NothingBeforeTheFirstStep) {
  const LidarPriorSpread s;
  const Matrix6d info = RegistrationInformation();
  EXPECT_EQ(s.Widen(info, 10.0), info);
  const SE3 lidar = Step(6.0, 0.01);
  const SE3 out = s.Correct(lidar, Step(6.0, 0.0));
  EXPECT_LT((out.p - lidar.p).norm(), 1e-15);
  EXPECT_LT(out.q.angularDistance(lidar.q), 1e-15);
}

TEST(LidarPriorSpread, ConstantBiasIsTakenOutOfTheLidarStep) {
  // Every lidar step pitches 0.0015 rad more and moves 2 cm further than the prior's: the mean
  // disagreement; the corrected step is the prior's.
  LidarPriorSpread s;
  const SE3 prior = Step(6.0, 0.002);
  const SE3 lidar = prior * Step(0.02, 0.0015);
  for (int k = 0; k < 20; ++k) s.Add(lidar, prior);
  EXPECT_EQ(s.count(), 20);
  EXPECT_NEAR(s.Mean()(0), 0.02, 1e-12);
  EXPECT_NEAR(s.Mean()(4), 0.0015, 1e-12);
  const SE3 corrected = s.Correct(lidar, prior);
  EXPECT_LT((corrected.p - prior.p).norm(), 1e-12);
  EXPECT_LT(corrected.q.angularDistance(prior.q), 1e-12);
  // A lidar step that varies about the mean keeps its variation.
  const SE3 other = prior * Step(0.05, 0.0015);
  EXPECT_NEAR((prior.Inverse() * s.Correct(other, prior)).p.x(), 0.03, 1e-12);
}

TEST(LidarPriorSpread, SpreadIsAddedToTheCovarianceAtTheBackEndsScale) {
  LidarPriorSpread s;
  const SE3 prior = Step(6.0, 0.0);
  s.Add(prior * Step(0.03, 0.001), prior);
  s.Add(prior * Step(-0.01, 0.003), prior);
  const Matrix6d spread = s.Spread();
  EXPECT_NEAR(spread(0, 0), (0.03 * 0.03 + 0.01 * 0.01) / 2.0, 1e-15);
  EXPECT_NEAR(spread(4, 4), (1e-6 + 9e-6) / 2.0, 1e-15);
  const double scale = 10.0;
  const Matrix6d info = RegistrationInformation();
  const Matrix6d wide = s.Widen(info, scale);
  // scale * wide^-1 = scale * info^-1 + spread.
  const Matrix6d cov_in = scale * info.llt().solve(Matrix6d::Identity());
  const Matrix6d cov_out = scale * wide.llt().solve(Matrix6d::Identity());
  EXPECT_LT((cov_out - cov_in - spread).norm(), 1e-9 * cov_in.norm());
  // Never tighter than the registration: info - wide is positive semi-definite.
  const Eigen::SelfAdjointEigenSolver<Matrix6d> es(info - wide);
  EXPECT_GT(es.eigenvalues().minCoeff(), -1e-6 * info.norm());
  // In x the spread (2.2 cm) dominates the registration's sqrt(10 / 1e4) = 3.2 cm only in part.
  EXPECT_GT(cov_out(0, 0), cov_in(0, 0));
}

TEST(LidarPriorSpread, AgreeingStepsKeepTheirWeight) {
  LidarPriorSpread s;
  const SE3 prior = Step(6.0, 0.001);
  for (int k = 0; k < 5; ++k) s.Add(prior, prior);
  const Matrix6d info = RegistrationInformation();
  EXPECT_LT((s.Widen(info, 10.0) - info).norm(), 1e-9 * info.norm());
}

}  // namespace
}  // namespace fusemap::pipeline
