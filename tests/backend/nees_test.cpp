// Consistency: over independent simulated drives with every factor on, the normalized estimation
// error squared of the final poses, e^T Sigma^-1 e with Sigma the marginal covariance, averages to
// its dimension: the mean over M runs lies in the 99% band of chi^2(6 M) / M.
#include <gtest/gtest.h>

#include <cmath>

#include "fusemap/backend/calibration_gate.h"
#include "fusemap/backend/keyframe_graph.h"
#include "fusemap/core/so3.h"
#include "fusemap/testing/simulated_drive.h"

namespace fusemap {
namespace {

// Quantile of chi^2(k) by Wilson-Hilferty (a fraction of a percent for k >= 50).
using calibration_gate::Chi2Quantile;

TEST(KeyFrameGraphNees, FinalPosesAreConsistentWithTheirCovariances) {
  constexpr int kRuns = 24;
  constexpr int kFrames = 90;
  const std::vector<int> probes = {0, 45, 89};
  std::vector<double> nees_sum(probes.size(), 0.0);
  for (int run = 0; run < kRuns; ++run) {
    SimulatedDriveOptions o;
    o.num_keyframes = kFrames;
    o.radius_m = 15.0;
    o.speed_mps = 5.0;
    o.loop_every = 8;
    o.seed = 1000 + run;
    const SimulatedDrive d = SimulateDrive(o);
    KeyFrameGraphConfig c;
    c.T_b_l = o.T_b_l;
    c.p_b_a = o.p_b_a;
    c.loop_loss =
        RobustLoss::kNone;  // a robust loss changes the noise model; keep it Gaussian here
    KeyFrameGraph g(c);
    for (int k = 0; k < kFrames; ++k) AddToGraph(d, k, g);
    g.Optimize(SolveKind::kBatch);
    g.Optimize(SolveKind::kBatch);  // after re-linearization of the IMU factors
    const std::vector<Matrix6d> cov = g.PoseCovariances(probes);
    for (size_t n = 0; n < probes.size(); ++n) {
      const int k = probes[n];
      const SE3 T = g.Pose(k);
      Vector6d e;
      e << T.p - d.truth[k].p, so3::LogQ(d.truth[k].q.conjugate() * T.q);
      nees_sum[n] += e.dot(cov[n].ldlt().solve(e));
    }
  }
  const double lo = Chi2Quantile(6.0 * kRuns, -2.5758) / kRuns;
  const double hi = Chi2Quantile(6.0 * kRuns, 2.5758) / kRuns;
  for (size_t n = 0; n < probes.size(); ++n) {
    const double mean = nees_sum[n] / kRuns;
    EXPECT_GT(mean, lo) << "key frame " << probes[n];
    EXPECT_LT(mean, hi) << "key frame " << probes[n];
    std::cout << "mean NEES of key frame " << probes[n] << ": " << mean << " (99% band " << lo
              << " .. " << hi << ")\n";
  }
}

}  // namespace
}  // namespace fusemap
