// Noise-free pre-integration at 200 Hz over 1 s reproduces closed-form relative motion.
#include <gtest/gtest.h>

#include "fusemap/core/so3.h"
#include "fusemap/preintegration/imu_preintegration.h"
#include "fusemap/preintegration/imu_samples.h"
#include "fusemap/preintegration/imu_scenario.h"

namespace fusemap {
namespace {

using Eigen::Quaterniond;
using Eigen::Vector3d;

struct Case {
  const char* name;
  ImuScenario scenario;
};

std::vector<Case> Cases() {
  const Quaterniond tilt = so3::ExpQ(Vector3d(0.3, -0.2, 1.0));
  return {
      {"at_rest", ImuScenario::AtRest(tilt, Vector3d(1, 2, 3))},
      {"constant_rate_and_acceleration", ImuScenario::ConstantRateAndAcceleration(
                                             tilt, Vector3d(0, 0, 0), Vector3d(2, -1, 0.5),
                                             Vector3d(0.3, -0.5, 0.8), Vector3d(0.5, 1.0, -0.2))},
      {"circle_with_gravity", ImuScenario::Circle(20.0, 10.0)},
  };
}

void ExpectPredictsTruth(const ImuScenario& sc, const Vector3d& ba, const Vector3d& bg,
                         const char* name) {
  ImuSimOptions opt;
  opt.rate_hz = 200.0;
  opt.ba0 = ba;
  opt.bg0 = bg;
  const double t0 = 0.25, t1 = 1.25;
  const auto samples = SimulateImu(sc, t0, t1, opt);
  const auto pre = ImuPreintegration::FromSamples(samples, ImuNoise{}, ba, bg);
  EXPECT_NEAR(pre.dt(), 1.0, 1e-12);

  NavState xi = sc.StateAt(t0);
  xi.ba = ba;
  xi.bg = bg;
  const NavState xj = sc.StateAt(t1);
  const NavState pred = pre.Predict(xi);
  EXPECT_LT((pred.p - xj.p).norm(), 1e-4) << name;
  EXPECT_LT(so3::LogQ(pred.q.conjugate() * xj.q).norm(), 1e-5) << name;
  EXPECT_LT((pred.v - xj.v).norm(), 1e-4) << name;

  NavState xj_b = xj;
  xj_b.ba = ba;
  xj_b.bg = bg;
  const Vector15d r = pre.Residual(xi, xj_b);
  EXPECT_LT(r.head<3>().norm(), 1e-4) << name;
  EXPECT_LT(r.segment<3>(3).norm(), 1e-5) << name;
  EXPECT_LT(r.segment<3>(6).norm(), 1e-4) << name;
  EXPECT_EQ(r.tail<6>().norm(), 0.0) << name;
}

TEST(ImuScenarios, NoiseFreePreintegrationReproducesTrueRelativeMotion) {
  for (const Case& c : Cases())
    ExpectPredictsTruth(c.scenario, Vector3d::Zero(), Vector3d::Zero(), c.name);
}

TEST(ImuScenarios, KnownBiasesAreRemoved) {
  const Vector3d ba(0.1, -0.2, 0.05), bg(0.01, 0.02, -0.015);
  for (const Case& c : Cases()) ExpectPredictsTruth(c.scenario, ba, bg, c.name);
}

TEST(ImuScenarios, AtRestDeltasAreGravityOnly) {
  const Quaterniond R = so3::ExpQ(Vector3d(0.1, 0.4, -0.3));
  const auto samples = SimulateImu(ImuScenario::AtRest(R, Vector3d::Zero()), 0.0, 1.0, {});
  const auto pre =
      ImuPreintegration::FromSamples(samples, ImuNoise{}, Vector3d::Zero(), Vector3d::Zero());
  // At rest the accelerometer reads R^T (-g_w): alpha = 1/2 R^T(-g) T^2, beta = R^T(-g) T.
  const Vector3d f = R.conjugate() * Vector3d(0, 0, kGravity);
  EXPECT_LT((pre.alpha() - 0.5 * f).norm(), 1e-12);
  EXPECT_LT((pre.beta() - f).norm(), 1e-12);
  EXPECT_LT(so3::LogQ(pre.delta_q()).norm(), 1e-15);
}

TEST(ImuScenarios, IntervalEndsAreInterpolatedToKeyFrameTimes) {
  // Key frames between samples: the interpolated ends make dt exact and keep the accuracy.
  const ImuScenario sc = ImuScenario::Circle(15.0, 8.0);
  const auto all = SimulateImu(sc, 0.0, 2.0, {});
  const int64_t ti = 301'234'567, tj = 1'302'345'678;
  const auto slice = SliceImu(all, ti, tj);
  ASSERT_EQ(slice.front().t_ns, ti);
  ASSERT_EQ(slice.back().t_ns, tj);
  const auto pre =
      ImuPreintegration::FromSamples(slice, ImuNoise{}, Vector3d::Zero(), Vector3d::Zero());
  EXPECT_NEAR(pre.dt(), 1.001111111, 1e-12);
  const NavState pred = pre.Predict(sc.StateAt(NsToSec(ti)));
  const NavState truth = sc.StateAt(NsToSec(tj));
  EXPECT_LT((pred.p - truth.p).norm(), 1e-3);
  EXPECT_LT(so3::LogQ(pred.q.conjugate() * truth.q).norm(), 1e-5);
}

}  // namespace
}  // namespace fusemap
