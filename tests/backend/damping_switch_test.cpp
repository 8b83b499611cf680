// SparseLm's damping switch (gauss_newton_first): undamped steps while they are accepted, damped
// (Levenberg-Marquardt) ones from the first rejected step on, or from the first poorly predicted
// one when gauss_newton_min_quality asks for it. On r(x) = atan(x), whose Gauss-Newton (= Newton)
// iteration converges for |x0| < 1.39 and diverges beyond.
#include <ceres/sized_cost_function.h>
#include <gtest/gtest.h>

#include <cmath>

#include "fusemap/backend/solver_options.h"
#include "fusemap/backend/sparse_lm.h"

namespace fusemap {
namespace {

class Atan final : public ceres::SizedCostFunction<1, 1> {
 public:
  bool Evaluate(double const* const* p, double* r, double** j) const override {
    r[0] = std::atan(p[0][0]);
    if (j && j[0]) j[0][0] = 1.0 / (1.0 + p[0][0] * p[0][0]);
    return true;
  }
};

SparseLmSummary Solve(double x0, double min_quality, double* x_out = nullptr,
                      bool keep_last = false) {
  double x = x0;
  Atan cost;
  SparseLm lm;
  lm.AddResidualBlock(&cost, nullptr, {lm.AddParameterBlock(&x, 1)});
  SolverSettings settings;
  settings.num_threads = 1;
  SparseLmOptions o = MakeSparseLmOptions(settings);  // gauss_newton_first
  o.gauss_newton_min_quality = min_quality;
  o.keep_last_decrease = keep_last;
  o.max_step_extension = 1.0;  // plain steps
  const SparseLmSummary s = lm.Solve(o);
  if (x_out) *x_out = x;
  return s;
}

TEST(DampingSwitch, GoodStartStaysUndamped) {
  double x = 0.0;
  const SparseLmSummary s = Solve(0.5, 0.0, &x);
  EXPECT_EQ(s.termination, SparseLmSummary::Termination::kConvergence) << s.message;
  EXPECT_GT(s.successful_steps, 2);
  EXPECT_EQ(s.gauss_newton_steps, s.successful_steps);
  EXPECT_LT(std::abs(x), 1e-3);
}

TEST(DampingSwitch, PoorlyPredictedButAcceptedStepSwitchesOnlyWhenAskedTo) {
  // From 1.35 the first undamped step lowers the cost by ~5 % of the predicted decrease.
  const SparseLmSummary must = Solve(1.35, 0.0);
  EXPECT_EQ(must.termination, SparseLmSummary::Termination::kConvergence) << must.message;
  EXPECT_EQ(must.gauss_newton_steps, must.successful_steps);  // never damped
  const SparseLmSummary early = Solve(1.35, 0.1);
  EXPECT_EQ(early.termination, SparseLmSummary::Termination::kConvergence) << early.message;
  EXPECT_EQ(early.gauss_newton_steps, 1);  // damped from the second step on
  EXPECT_GT(early.successful_steps, 1);
}

TEST(DampingSwitch, RejectedStepSwitchesToDamping) {
  // From 2 the undamped step overshoots to -3.5, where |atan| is larger: rejected.
  double x = 0.0;
  const SparseLmSummary s = Solve(2.0, 0.0, &x);
  EXPECT_EQ(s.termination, SparseLmSummary::Termination::kConvergence) << s.message;
  EXPECT_EQ(s.gauss_newton_steps, 0);
  EXPECT_GT(s.iterations, s.successful_steps);  // the rejected step counts as an iteration
  EXPECT_LT(std::abs(x), 1e-3);
}

TEST(DampingSwitch, KeepingTheLastDecreaseEndsNoHigher) {
  const SparseLmSummary ceres_like = Solve(2.0, 0.0, nullptr, false);
  const SparseLmSummary kept = Solve(2.0, 0.0, nullptr, true);
  EXPECT_LE(kept.final_cost, ceres_like.final_cost);
}

}  // namespace
}  // namespace fusemap
