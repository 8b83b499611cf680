// APE / RPE and their statistics on trajectories whose errors are known in closed form.
#include "fusemap/eval/pose_error.h"

#include <gtest/gtest.h>

#include <cmath>

#include "eval_test_util.h"
#include "fusemap/core/error.h"
#include "fusemap/eval/alignment.h"

namespace fusemap::eval {
namespace {

Eigen::Matrix3d Rz(double deg) {
  return Eigen::AngleAxisd(deg * M_PI / 180.0, Eigen::Vector3d::UnitZ()).toRotationMatrix();
}

/// Poses along x with the given step, heading about z turning by turn_deg per pose.
Trajectory Line(size_t n, double step, double turn_deg = 0.0) {
  Trajectory t;
  t.source = "line";
  for (size_t i = 0; i < n; ++i) {
    t.t_ns.push_back(static_cast<int64_t>(i) * 100000000);
    t.T_w_b.push_back(test::Pose(Rz(turn_deg * static_cast<double>(i)),
                                 Eigen::Vector3d(step * static_cast<double>(i), 0, 0)));
  }
  return t;
}

TEST(ErrorStats, MatchNumpyDefinitions) {
  const ErrorStats s = ComputeStats({4.0, 1.0, 3.0, 2.0});
  EXPECT_EQ(s.count, 4u);
  EXPECT_DOUBLE_EQ(s.rmse, std::sqrt(7.5));
  EXPECT_DOUBLE_EQ(s.mean, 2.5);
  EXPECT_DOUBLE_EQ(s.median, 2.5);           // even count: mean of the two middle values
  EXPECT_DOUBLE_EQ(s.std, std::sqrt(1.25));  // population std (ddof = 0)
  EXPECT_EQ(s.min, 1.0);
  EXPECT_EQ(s.max, 4.0);
  EXPECT_DOUBLE_EQ(s.sse, 30.0);
  EXPECT_EQ(ComputeStats({3.0, 1.0, 2.0}).median, 2.0);
  EXPECT_THROW(ComputeStats({}), NumericError);
  EXPECT_THROW(ComputeStats({1.0, std::nan("")}), NumericError);
}

TEST(Ape, ConstantOffsetGivesExactlyThatOffset) {
  const Trajectory ref = test::WavyTrajectory(100);
  Trajectory est = ref;
  const Eigen::Vector3d d(0.3, -0.4, 1.2);  // |d| = 1.3
  for (Eigen::Matrix4d& P : est.T_w_b) P.topRightCorner<3, 1>() += d;
  const ErrorSeries trans = ComputeApe(ref, est, PoseRelation::kTranslation);
  EXPECT_NEAR(trans.stats.rmse, 1.3, 1e-12);
  EXPECT_NEAR(trans.stats.min, 1.3, 1e-12);
  EXPECT_NEAR(trans.stats.max, 1.3, 1e-12);
  EXPECT_NEAR(trans.stats.std, 0.0, 1e-12);
  // Full: E = [I | R_ref^T d], so ||E - I||_F = |d|.
  EXPECT_NEAR(ComputeApe(ref, est, PoseRelation::kFull).stats.max, 1.3, 1e-12);
  EXPECT_NEAR(ComputeApe(ref, est, PoseRelation::kRotationDeg).stats.max, 0.0, 1e-9);
  // SE(3) alignment removes it.
  const Trajectory aligned = ApplyAlignment(est, ComputeAlignment(ref, est, AlignMode::kSE3));
  EXPECT_LT(ComputeApe(ref, aligned, PoseRelation::kTranslation).stats.max, 1e-12);
}

TEST(Ape, KnownRotationGivesItsAngle) {
  const Trajectory ref = test::WavyTrajectory(100);
  // World-frame rotation A about the origin: E_i = R_i^T A R_i has the angle of A at every pose.
  const Eigen::Matrix3d A =
      Eigen::AngleAxisd(10.0 * M_PI / 180.0, Eigen::Vector3d(1, 2, 3).normalized())
          .toRotationMatrix();
  Trajectory est = ref;
  for (Eigen::Matrix4d& P : est.T_w_b) P = (test::Pose(A, Eigen::Vector3d::Zero()) * P).eval();
  const ErrorSeries rot = ComputeApe(ref, est, PoseRelation::kRotationDeg);
  EXPECT_NEAR(rot.stats.min, 10.0, 1e-10);
  EXPECT_NEAR(rot.stats.max, 10.0, 1e-10);
  // ||E - I||_F of a rotation by theta is 2 sqrt(2) sin(theta / 2) (plus the translation part).
  Trajectory body = ref;
  for (Eigen::Matrix4d& P : body.T_w_b) P.topLeftCorner<3, 3>() = P.topLeftCorner<3, 3>() * Rz(5.0);
  EXPECT_NEAR(ComputeApe(ref, body, PoseRelation::kRotationDeg).stats.rmse, 5.0, 1e-10);
  EXPECT_NEAR(ComputeApe(ref, body, PoseRelation::kFull).stats.rmse,
              2.0 * std::sqrt(2.0) * std::sin(2.5 * M_PI / 180.0), 1e-12);
  EXPECT_NEAR(ComputeApe(ref, body, PoseRelation::kTranslation).stats.max, 0.0, 1e-15);
  // A rigidly moved copy, SE(3)-aligned, has no error in any relation.
  const Trajectory aligned = ApplyAlignment(est, ComputeAlignment(ref, est, AlignMode::kSE3));
  EXPECT_LT(ComputeApe(ref, aligned, PoseRelation::kRotationDeg).stats.max, 1e-9);
  EXPECT_LT(ComputeApe(ref, aligned, PoseRelation::kFull).stats.max, 1e-11);
}

TEST(Ape, ScaledCopyWithSim3IsZero) {
  const Trajectory ref = test::WavyTrajectory(100);
  Trajectory est = ref;
  for (Eigen::Matrix4d& P : est.T_w_b)
    P.topRightCorner<3, 1>() = 3.0 * P.topRightCorner<3, 1>() + Eigen::Vector3d(1, 1, 1);
  const Trajectory aligned = ApplyAlignment(est, ComputeAlignment(ref, est, AlignMode::kSim3));
  EXPECT_LT(ComputeApe(ref, aligned, PoseRelation::kTranslation).stats.max, 1e-11);
  EXPECT_LT(ComputeApe(ref, aligned, PoseRelation::kFull).stats.max, 1e-11);
  // SE(3) cannot undo the scale.
  const Trajectory se3 = ApplyAlignment(est, ComputeAlignment(ref, est, AlignMode::kSE3));
  EXPECT_GT(ComputeApe(ref, se3, PoseRelation::kTranslation).stats.rmse, 1.0);
}

TEST(Rpe, PairsFollowEvo) {
  const Trajectory est = Line(10, 1.1);
  const Trajectory ref = Line(10, 1.0);
  using Pairs = std::vector<std::pair<size_t, size_t>>;
  EXPECT_EQ(RpePairs(est, {3.0, DeltaUnit::kFrames, false}), (Pairs{{0, 3}, {3, 6}, {6, 9}}));
  EXPECT_EQ(RpePairs(est, {1.0, DeltaUnit::kFrames, false}).size(), 9u);
  // Metres: the first index whose travelled path reaches delta, then again from there.
  EXPECT_EQ(RpePairs(est, {2.1, DeltaUnit::kMeters, false}), (Pairs{{2, 4}, {4, 6}, {6, 8}}));
  EXPECT_EQ(RpePairs(ref, {2.1, DeltaUnit::kMeters, false}), (Pairs{{3, 6}, {6, 9}}));
  const ErrorSeries from_est =
      ComputeRpe(ref, est, PoseRelation::kTranslation, {2.1, DeltaUnit::kMeters, false});
  const ErrorSeries from_ref =
      ComputeRpe(ref, est, PoseRelation::kTranslation, {2.1, DeltaUnit::kMeters, true});
  EXPECT_EQ(from_est.pairs.front(), (std::pair<size_t, size_t>{2, 4}));
  EXPECT_EQ(from_ref.pairs.front(), (std::pair<size_t, size_t>{3, 6}));
  EXPECT_EQ(from_ref.index, (std::vector<size_t>{6, 9}));
  EXPECT_THROW(RpePairs(est, {0.0, DeltaUnit::kFrames, false}), ConfigError);
  EXPECT_THROW(RpePairs(est, {-1.0, DeltaUnit::kMeters, false}), ConfigError);
  EXPECT_THROW(RpePairs(est, {1.5, DeltaUnit::kFrames, false}), ConfigError);
  EXPECT_THROW(RpePairs(est, {10.0, DeltaUnit::kFrames, false}), NumericError);
  EXPECT_THROW(RpePairs(est, {6.0, DeltaUnit::kMeters, false}), NumericError);
  // Deltas beyond any index (1e18 fits a size_t, 2e19 and 1e308 do not): no pair, at once.
  for (const double huge : {1e18, 2e19, 1e308}) {
    EXPECT_THROW(RpePairs(est, {huge, DeltaUnit::kFrames, false}), NumericError) << huge;
    EXPECT_THROW(RpePairs(est, {huge, DeltaUnit::kMeters, false}), NumericError) << huge;
  }
}

TEST(Rpe, KnownDriftGivesItsRate) {
  // The estimate travels 1.1 m per frame where the reference travels 1 m: 0.1 m per frame.
  const ErrorSeries e1 = ComputeRpe(Line(20, 1.0), Line(20, 1.1), PoseRelation::kTranslation, {});
  EXPECT_NEAR(e1.stats.min, 0.1, 1e-12);
  EXPECT_NEAR(e1.stats.max, 0.1, 1e-12);
  const ErrorSeries e4 = ComputeRpe(Line(20, 1.0), Line(20, 1.1), PoseRelation::kTranslation,
                                    {4.0, DeltaUnit::kFrames, false});
  EXPECT_NEAR(e4.stats.rmse, 0.4, 1e-12);
  EXPECT_EQ(e4.stats.count, 4u);  // (0,4) (4,8) (8,12) (12,16)
  // Heading that turns 1 deg per frame faster (rotation about z only, so everything commutes).
  const ErrorSeries r = ComputeRpe(Line(20, 1.0, 2.0), Line(20, 1.0, 3.0),
                                   PoseRelation::kRotationDeg, {2.0, DeltaUnit::kFrames, false});
  EXPECT_NEAR(r.stats.min, 2.0, 1e-10);
  EXPECT_NEAR(r.stats.max, 2.0, 1e-10);
  // A rigidly moved copy has no relative error, in any relation.
  const Trajectory ref = test::WavyTrajectory(60);
  Trajectory est = ref;
  const Eigen::Matrix4d A =
      test::Pose(so3::Exp(Eigen::Vector3d(1.0, -0.5, 0.2)), Eigen::Vector3d(10, 20, 30));
  for (Eigen::Matrix4d& P : est.T_w_b) P = (A * P).eval();
  for (PoseRelation rel :
       {PoseRelation::kTranslation, PoseRelation::kRotationDeg, PoseRelation::kFull}) {
    EXPECT_LT(ComputeRpe(ref, est, rel, {}).stats.max, 1e-9) << PoseRelationName(rel);
  }
}

TEST(PoseRelation, NamesAndErrors) {
  for (PoseRelation r :
       {PoseRelation::kTranslation, PoseRelation::kRotationDeg, PoseRelation::kFull}) {
    EXPECT_EQ(PoseRelationFromName(PoseRelationName(r), "f"), r);
  }
  EXPECT_THROW(PoseRelationFromName("angle_deg", "--relation"), ConfigError);
  EXPECT_THROW(DeltaUnitFromName("deg", "--rpe-unit"), ConfigError);
  EXPECT_THROW(ComputeApe(test::WavyTrajectory(3), test::WavyTrajectory(4), PoseRelation::kFull),
               NumericError);
  // Rotation angle near pi stays right (quaternion form, not acos of the trace alone).
  EXPECT_NEAR(
      RelationError(test::Pose(Rz(179.9), Eigen::Vector3d::Zero()), PoseRelation::kRotationDeg),
      179.9, 1e-9);
  EXPECT_NEAR(
      RelationError(test::Pose(Rz(1e-6), Eigen::Vector3d::Zero()), PoseRelation::kRotationDeg),
      1e-6, 1e-15);
}

}  // namespace
}  // namespace fusemap::eval
