// The span error's growth on estimates whose error is built from a known mix of each pose's own
// (white) error and an accumulating (random-walk) one: the fit must return the mix per axis.
#include "fusemap/eval/error_growth.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <cstdio>
#include <limits>
#include <random>

#include "eval_test_util.h"
#include "fusemap/core/error.h"

namespace fusemap::eval {
namespace {

// A vehicle at rest at the origin (so that a pose error's rotation does not turn into a span's
// translation error), and an estimate perturbed on the right by e_k = c_k + j_k per axis:
// c_k a random walk of step sigma_walk, j_k white of sigma_own. A span of n poses then has
// mean square n sigma_walk^2 + 2 sigma_own^2 on each axis, its own share
// 2 sigma_own^2 / (2 sigma_own^2 + sigma_walk^2).
struct Mix {
  double own, walk;
};
void MakePair(const std::array<Mix, 6>& mix, size_t n, Trajectory* ref, Trajectory* est) {
  std::mt19937_64 rng(11);
  std::normal_distribution<double> g(0.0, 1.0);
  Eigen::Matrix<double, 6, 1> c = Eigen::Matrix<double, 6, 1>::Zero();
  ref->source = "ref";
  est->source = "est";
  for (size_t k = 0; k < n; ++k) {
    Eigen::Matrix<double, 6, 1> e;
    for (int a = 0; a < 6; ++a) {
      c[a] += mix[a].walk * g(rng);
      e[a] = c[a] + mix[a].own * g(rng);
    }
    const double angle = e.tail<3>().norm();
    const Eigen::Matrix3d R = angle > 0
                                  ? Eigen::AngleAxisd(angle, e.tail<3>() / angle).toRotationMatrix()
                                  : Eigen::Matrix3d::Identity();
    ref->T_w_b.push_back(Eigen::Matrix4d::Identity());
    est->T_w_b.push_back(test::Pose(R, e.head<3>()));
  }
}

TEST(ErrorGrowth, ReturnsEachAxisShareOfOwnAndAccumulatingError) {
  // Per axis: only own error, only accumulating, half and half (2 own^2 = walk^2), and the
  // same three in rotation (radians).
  const double s = std::sqrt(0.5);
  const std::array<Mix, 6> mix = {
      {{0.002, 0.0}, {0.0, 0.001}, {0.002 * s, 0.002}, {1e-4, 0.0}, {0.0, 5e-5}, {5e-5 * s, 5e-5}}};
  const std::array<double, 6> share = {1.0, 0.0, 0.5, 1.0, 0.0, 0.5};
  Trajectory ref, est;
  MakePair(mix, 4000, &ref, &est);
  const ErrorGrowth g = ComputeErrorGrowth(ref, est);
  ASSERT_EQ(g.spans, DefaultErrorGrowthSpans());
  EXPECT_EQ(g.pairs.front(), 3999u);
  for (int a = 0; a < 6; ++a) {
    const AxisErrorGrowth& x = g.axes[a];
    // 4000 poses, but the long spans overlap (about 200 independent 20-pose spans): the shares
    // within 0.08 of the mix (measured 0.000 to 0.055 off), the one-step rms within 5 %.
    std::printf("axis %d: own share %.3f (mix %.1f)\n", a, x.own_share, share[a]);
    EXPECT_NEAR(x.own_share, share[a], 0.08) << "axis " << a;
    const double step = std::sqrt(2 * mix[a].own * mix[a].own + mix[a].walk * mix[a].walk);
    EXPECT_NEAR(x.rms.front() / step, 1.0, 0.05) << "axis " << a;
    // The long span: 20 steps of the walk plus the two own errors.
    const double span20 = std::sqrt(2 * mix[a].own * mix[a].own + 20 * mix[a].walk * mix[a].walk);
    EXPECT_NEAR(x.rms.back() / span20, 1.0, 0.1) << "axis " << a;
    EXPECT_NEAR(x.own + x.accumulating, step * step, 0.1 * step * step) << "axis " << a;
  }
}

TEST(ErrorGrowth, AnExactEstimateHasNoErrorAndNoShare) {
  Trajectory ref, est;
  MakePair({}, 50, &ref, &est);
  const ErrorGrowth g = ComputeErrorGrowth(ref, est);
  for (const AxisErrorGrowth& x : g.axes) {
    EXPECT_EQ(x.own_share, 0.0);
    EXPECT_EQ(x.rms.back(), 0.0);
  }
}

TEST(ErrorGrowth, ShortTrajectoriesUseTheSpansThatFitAndRefuseBelowThree) {
  Trajectory ref, est;
  MakePair({{{0.01, 0.01}}}, 20, &ref, &est);  // spans 1, 2, 3, 5, 8 leave 10 or more pairs
  EXPECT_EQ(ComputeErrorGrowth(ref, est).spans, (std::vector<int>{1, 2, 3, 5, 8}));
  Trajectory r12, e12;
  MakePair({{{0.01, 0.01}}}, 12, &r12, &e12);
  try {
    ComputeErrorGrowth(r12, e12);
    FAIL() << "12 poses give spans 1 and 2 only";
  } catch (const NumericError& e) {
    EXPECT_NE(std::string(e.what()).find("12 poses give fewer than 3 spans"), std::string::npos)
        << e.what();
  }
}

TEST(ErrorGrowth, BadInputIsRefusedWithWhatWasWrong) {
  Trajectory ref, est;
  MakePair({}, 40, &ref, &est);
  Trajectory shorter = est;
  shorter.T_w_b.pop_back();
  EXPECT_THROW(ComputeErrorGrowth(ref, shorter), NumericError);
  EXPECT_THROW(ComputeErrorGrowth(ref, est, {1, 3, 3}), NumericError);
  EXPECT_THROW(ComputeErrorGrowth(ref, est, {0, 1, 2}), NumericError);
  est.T_w_b[7](0, 3) = std::numeric_limits<double>::quiet_NaN();
  try {
    ComputeErrorGrowth(ref, est);
    FAIL() << "a NaN pose must be refused";
  } catch (const NumericError& e) {
    EXPECT_NE(std::string(e.what()).find("pose 7 of est"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace fusemap::eval
