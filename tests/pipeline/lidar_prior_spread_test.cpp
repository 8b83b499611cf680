// LidarPriorSpread: the lidar odometry factor's step loses the mean disagreement with the prior's
// steps, and the disagreement's second moment plus the step's own disagreement about the mean are
// added to its covariance at the back end's scale.
#include <gtest/gtest.h>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <cmath>

#include "fusemap/core/error.h"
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
  EXPECT_EQ(*s.Widen(info, 10.0, Vector6d::Constant(0.1)), info);
  // With no mean yet, the corrected step is the registered one (prior * d).
  const SE3 lidar = Step(6.0, 0.01);
  const SE3 prior = Step(6.0, 0.0);
  const SE3 out = s.Correct(prior, LogDecoupled(prior.Inverse() * lidar));
  EXPECT_LT((out.p - lidar.p).norm(), 1e-12);
  EXPECT_LT(out.q.angularDistance(lidar.q), 1e-12);
}

TEST(LidarPriorSpread, ConstantBiasIsTakenOutOfTheLidarStep) {
  // Every lidar step pitches 0.0015 rad more and moves 2 cm further than the prior's: the mean
  // disagreement; the corrected step is the prior's.
  LidarPriorSpread s;
  const SE3 prior = Step(6.0, 0.002);
  const SE3 lidar = prior * Step(0.02, 0.0015);
  Vector6d d = Vector6d::Zero();
  for (int k = 0; k < 20; ++k) d = *s.Add(lidar, prior);
  EXPECT_EQ(s.count(), 20);
  EXPECT_NEAR(s.Mean()(0), 0.02, 1e-12);
  EXPECT_NEAR(s.Mean()(4), 0.0015, 1e-12);
  const SE3 corrected = s.Correct(prior, d);
  EXPECT_LT((corrected.p - prior.p).norm(), 1e-12);
  EXPECT_LT(corrected.q.angularDistance(prior.q), 1e-12);
  // A lidar step that varies about the mean keeps its variation.
  const SE3 other = prior * Step(0.05, 0.0015);
  EXPECT_NEAR((prior.Inverse() * s.Correct(prior, LogDecoupled(prior.Inverse() * other))).p.x(),
              0.03, 1e-12);
}

TEST(LidarPriorSpread, SpreadIsAddedToTheCovarianceAtTheBackEndsScale) {
  LidarPriorSpread s;
  const SE3 prior = Step(6.0, 0.0);
  s.Add(prior * Step(0.03, 0.001), prior);
  const Vector6d d = *s.Add(prior * Step(-0.01, 0.003), prior);
  EXPECT_NEAR(d(0), -0.01, 1e-15);
  EXPECT_NEAR(d(4), 0.003, 1e-15);
  const Matrix6d spread = s.Spread();
  EXPECT_NEAR(spread(0, 0), (0.03 * 0.03 + 0.01 * 0.01) / 2.0, 1e-15);
  EXPECT_NEAR(spread(4, 4), (1e-6 + 9e-6) / 2.0, 1e-15);
  const double scale = 10.0;
  const Matrix6d info = RegistrationInformation();
  const Matrix6d wide = *s.Widen(info, scale, d);
  // scale * wide^-1 = scale * info^-1 + spread + (d - mean) (d - mean)^T.
  const Vector6d own = d - s.Mean();
  EXPECT_NEAR(own(0), -0.02, 1e-15);
  const Matrix6d cov_in = scale * info.llt().solve(Matrix6d::Identity());
  const Matrix6d cov_out = scale * wide.llt().solve(Matrix6d::Identity());
  EXPECT_LT((cov_out - cov_in - spread - own * own.transpose()).norm(), 1e-9 * cov_in.norm());
  // Never tighter than the registration: info - wide is positive semi-definite.
  const Eigen::SelfAdjointEigenSolver<Matrix6d> es(info - wide);
  EXPECT_GT(es.eigenvalues().minCoeff(), -1e-6 * info.norm());
  // A step that strays further from the prior than the typical one weighs less than it.
  const Matrix6d typical = *s.Widen(info, scale, s.Mean());
  EXPECT_GT(wide.llt().solve(Matrix6d::Identity())(0, 0),
            typical.llt().solve(Matrix6d::Identity())(0, 0));
}

TEST(LidarPriorSpread, AgreeingStepsKeepTheirWeight) {
  LidarPriorSpread s;
  const SE3 prior = Step(6.0, 0.001);
  Vector6d d = Vector6d::Constant(1.0);
  for (int k = 0; k < 5; ++k) d = *s.Add(prior, prior);
  EXPECT_EQ(d, Vector6d::Zero());
  const Matrix6d info = RegistrationInformation();
  EXPECT_LT((*s.Widen(info, 10.0, d) - info).norm(), 1e-9 * info.norm());
}

TEST(LidarPriorSpread, NotFiniteOrNotPositiveDefiniteIsReportedNotHidden) {
  LidarPriorSpread s;
  const SE3 prior = Step(6.0, 0.0);
  SE3 broken = prior;
  broken.p.x() = std::nan("");
  EXPECT_FALSE(s.Add(broken, prior).has_value());
  EXPECT_EQ(s.count(), 0);
  const Vector6d d = *s.Add(prior * Step(0.02, 0.001), prior);
  Matrix6d singular = RegistrationInformation();
  singular.row(2).setZero();
  singular.col(2).setZero();
  EXPECT_FALSE(s.Widen(singular, 10.0, d).has_value());
  EXPECT_FALSE(s.Widen(Matrix6d::Constant(std::nan("")), 10.0, d).has_value());
  EXPECT_THROW(s.Widen(RegistrationInformation(), 0.0, d), Error);
}

}  // namespace
}  // namespace fusemap::pipeline
