// Fixes with multipath errors correlated over 20 s (the simulator's Gauss-Markov model) on a
// key-frame graph with noisy relative-pose odometry: weighed by GnssCorrelationScale they leave
// the key frames closer to the truth horizontally than weighed as independent fixes.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>
#include <vector>

#include "fusemap/backend/keyframe_graph.h"
#include "fusemap/core/conventions.h"
#include "fusemap/core/so3.h"
#include "fusemap/factors/gnss_factor.h"
#include "fusemap/sim/simulate.h"
#include "sim_test_util.h"

namespace fusemap {
namespace {

struct Drive {
  std::vector<NavState> truth;  // at the fixes
  std::vector<sim::SimGnssFix> fixes;
};

// A 2 km city drive, receiver: 0.3 m white noise plus 1.5 m multipath (tau 20 s) almost
// everywhere (range 1000 m), 1 Hz, no outages. Lidar sweeps are never cast.
const Drive& CorrelatedFixDrive() {
  static const Drive drive = [] {
    sim::SimConfig c = sim::test::ShortDrive(4, 2000.0);
    c.gnss.sigma_h_m = 0.3;
    c.gnss.sigma_v_m = 0.6;
    c.gnss.multipath_sigma_m = 1.5;
    c.gnss.multipath_tau_s = 20.0;
    c.gnss.multipath_range_m = 1000.0;
    const sim::SimResult s = sim::SimulateDrive(c);
    Drive d;
    for (const sim::SimGnssFix& f : s.gnss) {
      auto it = std::lower_bound(s.truth.begin(), s.truth.end(), f.fix.t_ns,
                                 [](const NavState& a, int64_t t) { return a.t_ns < t; });
      if (it == s.truth.end() || it->t_ns != f.fix.t_ns) continue;
      d.truth.push_back(*it);
      d.fixes.push_back(f);
    }
    return d;
  }();
  return drive;
}

// Odometry between consecutive key frames: the true relative pose times seeded noise of the
// covariance it is given with (5 cm, 0.2 mrad per axis and step).
// error_state: the slow error in the state (AddGnssWithError) with the simulator's split of each
// fix's stated variance into multipath and white noise, instead of the covariance scaling.
double HorizontalRms(double correlation_time_s, uint64_t seed, bool error_state = false) {
  const Drive& d = CorrelatedFixDrive();
  KeyFrameGraphConfig gc;
  gc.use.lidar = gc.use.imu = gc.use.loop = gc.use.wheel = false;
  gc.use.prior = gc.use.gnss = gc.use.odometry = true;
  gc.gnss_loss = RobustLoss::kHuber;
  gc.gnss_loss_scale = 2.8;
  KeyFrameGraph g(gc);
  std::mt19937 rng(static_cast<std::mt19937::result_type>(seed));
  std::normal_distribution<double> normal;
  const double sp = 0.05, sr = 2e-4;
  Matrix6d cov = Matrix6d::Zero();
  cov.diagonal() << sp * sp, sp * sp, sp * sp, sr * sr, sr * sr, sr * sr;
  SE3 dead_reckoned(d.truth[0].q, d.truth[0].p);
  for (size_t k = 0; k < d.truth.size(); ++k) {
    const SE3 T_w_k(d.truth[k].q, d.truth[k].p);
    if (k > 0) {
      const SE3 T_w_i(d.truth[k - 1].q, d.truth[k - 1].p);
      const Eigen::Vector3d dp(sp * normal(rng), sp * normal(rng), sp * normal(rng));
      const Eigen::Vector3d dr(sr * normal(rng), sr * normal(rng), sr * normal(rng));
      RelativePoseMeasurement m;
      m.T_i_j = T_w_i.Inverse() * T_w_k * SE3(so3::ExpQ(dr), dp);
      m.covariance = cov;
      dead_reckoned = dead_reckoned * m.T_i_j;
      NavState init = d.truth[k];
      init.p = dead_reckoned.p;
      init.q = dead_reckoned.q;
      g.AddKeyFrame(init);
      g.AddOdometry(static_cast<int>(k - 1), static_cast<int>(k), m);
    } else {
      g.AddKeyFrame(d.truth[0]);
      g.AddPrior(0, d.truth[0], Matrix6d::Identity() * 100.0, Matrix9d::Identity());
    }
    const double dt_s = k == 0 ? 0.0 : NsToSec(d.truth[k].t_ns - d.truth[k - 1].t_ns);
    const int ki = static_cast<int>(k);
    if (error_state) {
      const Eigen::Matrix3d cov_w = Eigen::Vector3d(0.09, 0.09, 0.36).asDiagonal();
      const Eigen::Matrix3d cov_e =
          d.fixes[k].fix.cov_enu - cov_w + 1e-4 * Eigen::Matrix3d::Identity();
      g.AddGnssWithError(ki, d.fixes[k].p_w_a_measured, cov_w);
      if (k == 0) {
        g.AddGnssErrorPrior(0, cov_e);
      } else {
        g.AddGnssErrorLink(ki - 1, ki, dt_s, correlation_time_s, cov_e);
      }
      continue;
    }
    g.AddGnss(ki, d.fixes[k].p_w_a_measured,
              GnssCorrelationScale(correlation_time_s, dt_s) * d.fixes[k].fix.cov_enu);
  }
  g.Optimize(SolveKind::kBatch);
  double sum = 0.0;
  for (size_t k = 0; k < d.truth.size(); ++k) {
    sum += (g.State(static_cast<int>(k)).p - d.truth[k].p).head<2>().squaredNorm();
  }
  return std::sqrt(sum / static_cast<double>(d.truth.size()));
}

// Measured (odometry-noise seeds 1, 2, 3): 1.66 / 1.66 / 1.72 m with independent fixes, 0.99 /
// 0.92 / 1.23 m with tau 20 s (ratios 0.60, 0.55, 0.71). Tolerance: the model must lower the
// horizontal error by at least 20 % on each seed.
TEST(GnssCorrelationGraph, CorrelationWeightedFixesBeatIndependentFixes) {
  ASSERT_GT(CorrelatedFixDrive().truth.size(), 150u);
  for (uint64_t seed : {1, 2, 3}) {
    const double white = HorizontalRms(0.0, seed);
    const double corr = HorizontalRms(20.0, seed);
    const double state = HorizontalRms(20.0, seed, true);
    std::printf(
        "seed %d: horizontal rms, independent fixes %.3f m, tau 20 s %.3f m, error state %.3f m\n",
        static_cast<int>(seed), white, corr, state);
    EXPECT_LT(corr, 0.8 * white) << seed;
    EXPECT_LT(state, 0.8 * white) << seed;
  }
}

}  // namespace
}  // namespace fusemap
