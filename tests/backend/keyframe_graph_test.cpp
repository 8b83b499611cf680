// The key-frame graph on small simulated drives: all factors together, incremental against batch,
// factor switches, the gauge rule, bad factors named, reports and marginal covariances.
#include "fusemap/backend/keyframe_graph.h"

#include <ceres/sized_cost_function.h>
#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <cmath>
#include <nlohmann/json.hpp>

#include "fusemap/core/error.h"
#include "fusemap/core/so3.h"
#include "fusemap/testing/simulated_drive.h"

namespace fusemap {
namespace {

SimulatedDriveOptions SmallDrive(int n = 160) {
  SimulatedDriveOptions o;
  o.num_keyframes = n;
  o.radius_m = 15.0;
  o.speed_mps = 5.0;  // a lap is ~19 s = 75 key frames
  o.loop_every = 10;
  return o;
}

KeyFrameGraphConfig ConfigFor(const SimulatedDriveOptions& o) {
  KeyFrameGraphConfig c;
  c.T_b_l = o.T_b_l;
  c.p_b_a = o.p_b_a;
  return c;
}

double RmsPositionError(const KeyFrameGraph& g, const SimulatedDrive& d) {
  double s = 0.0;
  for (int k = 0; k < g.NumKeyFrames(); ++k) s += (g.Pose(k).p - d.truth[k].p).squaredNorm();
  return std::sqrt(s / g.NumKeyFrames());
}

double MaxRotationError(const KeyFrameGraph& g, const SimulatedDrive& d) {
  double m = 0.0;
  for (int k = 0; k < g.NumKeyFrames(); ++k)
    m = std::max(m, so3::LogQ(d.truth[k].q.conjugate() * g.Pose(k).q).norm());
  return m;
}

TEST(SimulatedDrive, ImuSamplesAreDerivativesOfTheTrajectory) {
  const SimulatedDriveOptions o = SmallDrive();
  const double t = 3.7, h = 1e-5;
  const TrajectoryPoint a = SimulatedTrajectory(o, t - h), b = SimulatedTrajectory(o, t + h),
                        c = SimulatedTrajectory(o, t);
  EXPECT_LT((so3::LogQ(a.T_w_b.q.conjugate() * b.T_w_b.q) / (2 * h) - c.omega_b).norm(), 1e-6);
  EXPECT_LT(((b.T_w_b.p - a.T_w_b.p) / (2 * h) - c.v_w).norm(), 1e-6);
  EXPECT_LT(((b.v_w - a.v_w) / (2 * h) - c.a_w).norm(), 1e-6);
}

TEST(KeyFrameGraph, AllFactorsBatchRecoversTheTruth) {
  const SimulatedDrive d = SimulateDrive(SmallDrive());
  KeyFrameGraph g(ConfigFor(d.options));
  for (int k = 0; k < d.options.num_keyframes; ++k) AddToGraph(d, k, g);
  const double rms_before = RmsPositionError(g, d);
  const SolveReport r = g.Optimize(SolveKind::kBatch);
  EXPECT_EQ(r.kind, "batch");
  EXPECT_EQ(r.vertices, 160);
  EXPECT_EQ(r.edges_by_type.at("lidar"), 159);
  EXPECT_EQ(r.edges_by_type.at("imu"), 159);
  EXPECT_EQ(r.edges_by_type.at("gnss"), 160);
  EXPECT_EQ(r.edges_by_type.at("prior"), 2);
  EXPECT_EQ(r.edges_by_type.at("loop"), static_cast<int>(d.loops.size()));
  EXPECT_GT(d.loops.size(), 5u);
  EXPECT_LT(r.cost_after, r.cost_before);
  EXPECT_TRUE(r.converged) << r.termination;
  EXPECT_GT(rms_before, 0.5);
  EXPECT_LT(RmsPositionError(g, d), 0.2);  // GNSS 0.3 m / 0.6 m, lidar 5 cm per step
  EXPECT_LT(MaxRotationError(g, d), 0.01);
  // Biases are observed through the IMU factors.
  EXPECT_LT((g.State(80).bg - d.truth[80].bg).norm(), 5e-4);

  const nlohmann::json j = ToJson(r);
  EXPECT_EQ(j["edges_by_type"]["imu"], 159);
  EXPECT_EQ(j["vertices"], 160);
  EXPECT_NE(FormatReport(r).find("160 vertices"), std::string::npos) << FormatReport(r);
}

TEST(KeyFrameGraph, IncrementalReachesTheBatchSolution) {
  // Two copies of the same drive: the graphs re-linearize their IMU pre-integrations in place.
  const SimulatedDrive d = SimulateDrive(SmallDrive()), d_batch = SimulateDrive(SmallDrive());
  KeyFrameGraphConfig c = ConfigFor(d.options);
  c.optimize_every = 40;
  KeyFrameGraph inc(c), batch(c);
  for (int k = 0; k < d.options.num_keyframes; ++k) {
    AddToGraph(d, k, inc);
    AddToGraph(d_batch, k, batch);
    if (inc.OptimizationDue()) inc.Optimize();
  }
  inc.Optimize();
  batch.Optimize(SolveKind::kBatch);
  ASSERT_EQ(inc.reports().size(), 5u);  // at 40, 80, 120, 160 and the final call
  EXPECT_EQ(inc.reports()[0].vertices, 40);
  EXPECT_EQ(inc.reports()[1].index, 2);
  for (int k = 0; k < d.options.num_keyframes; ++k) {
    EXPECT_LT((inc.Pose(k).p - batch.Pose(k).p).norm(), 1e-3) << k;
  }
}

TEST(KeyFrameGraph, WindowSolveMovesOnlyTheNewestKeyFramesAndApproachesTheFullSolve) {
  for (const char* solver : {"fusemap", "ceres"}) {
    SCOPED_TRACE(solver);
    const SimulatedDrive d = SimulateDrive(SmallDrive()), d_full = SimulateDrive(SmallDrive());
    KeyFrameGraphConfig c = ConfigFor(d.options);
    c.solver.solver = solver;
    KeyFrameGraph win(c), full(c);
    for (int k = 0; k < 120; ++k) {
      AddToGraph(d, k, win);
      AddToGraph(d_full, k, full);
    }
    win.Optimize(SolveKind::kBatch);
    full.Optimize(SolveKind::kBatch);
    for (int k = 120; k < 160; ++k) {
      AddToGraph(d, k, win);
      AddToGraph(d_full, k, full);
    }
    std::vector<SE3> before;
    for (int k = 0; k < 160; ++k) before.push_back(win.Pose(k));
    const SolveReport r = win.Optimize(SolveKind::kWindow, 50);
    full.Optimize(SolveKind::kBatch);
    EXPECT_EQ(r.kind, "window");
    EXPECT_EQ(r.vertices, 50);
    EXPECT_TRUE(r.converged) << r.termination;
    for (int k = 0; k < 110; ++k) {  // held: bit for bit
      EXPECT_EQ(win.Pose(k).p, before[static_cast<size_t>(k)].p) << k;
    }
    double moved = 0.0, off = 0.0;
    for (int k = 110; k < 160; ++k) {
      moved = std::max(moved, (win.Pose(k).p - before[static_cast<size_t>(k)].p).norm());
      off = std::max(off, (win.Pose(k).p - full.Pose(k).p).norm());
    }
    EXPECT_GT(moved, 0.1);  // the new key frames started from their perturbed guesses
    // Conditioned on the older key frames at their estimates instead of re-estimating them: near
    // the full solution (measured 0.15 m), not equal (loops reach back past the window).
    EXPECT_LT(off, 0.3);
    EXPECT_LT(RmsPositionError(win, d), 0.2);
  }
  KeyFrameGraph g(ConfigFor(SmallDrive(5)));
  EXPECT_THROW(g.Optimize(SolveKind::kWindow, 0), ConfigError);
}

TEST(KeyFrameGraph, WindowSolveFindsItsFactorsWhateverTheOrderTheyCameIn) {
  // A window solve skips the factors that arrived before any factor could reach its window. In
  // drive order that skips most of the graph; with the factors added newest key frame first
  // nothing can be skipped. Both must see the same factors and land on the same poses.
  const SimulatedDrive d = SimulateDrive(SmallDrive()), d_rev = SimulateDrive(SmallDrive());
  const KeyFrameGraphConfig c = ConfigFor(d.options);
  KeyFrameGraph in_order(c), reversed(c);
  for (int k = 0; k < 160; ++k) AddToGraph(d, k, in_order);
  for (int k = 0; k < 160; ++k) reversed.AddKeyFrame(d_rev.initial[k]);
  for (int k = 159; k >= 0; --k) AddFactorsToGraph(d_rev, k, reversed);
  ASSERT_EQ(in_order.NumFactors(), reversed.NumFactors());
  const SolveReport a = in_order.Optimize(SolveKind::kWindow, 50);
  const SolveReport b = reversed.Optimize(SolveKind::kWindow, 50);
  EXPECT_EQ(a.vertices, 50);
  EXPECT_EQ(a.vertices, b.vertices);
  EXPECT_EQ(a.edges, b.edges);
  EXPECT_EQ(a.edges_by_type, b.edges_by_type);
  EXPECT_GT(a.edges_by_type.at("loop"), 0);
  EXPECT_NEAR(a.cost_after, b.cost_after, 1e-9 * a.cost_before);
  for (int k = 0; k < 160; ++k) {
    EXPECT_LT((in_order.Pose(k).p - reversed.Pose(k).p).norm(), 1e-6) << k;
    if (k < 110) {
      EXPECT_EQ(in_order.Pose(k).p, d.initial[k].p) << k;  // held
    }
  }
}

TEST(KeyFrameGraph, SwitchesLeaveFactorsOut) {
  SimulatedDriveOptions o = SmallDrive();
  const SimulatedDrive d = SimulateDrive(o);
  KeyFrameGraphConfig c = ConfigFor(o);
  c.use.imu = false;
  c.use.loop = false;
  KeyFrameGraph g(c);
  for (int k = 0; k < o.num_keyframes; ++k) AddToGraph(d, k, g);
  const SolveReport r = g.Optimize(SolveKind::kBatch);
  EXPECT_EQ(r.edges_by_type.count("imu"), 0u);
  EXPECT_EQ(r.edges_by_type.count("loop"), 0u);
  EXPECT_EQ(r.edges_by_type.at("prior"), 1);  // the speed-bias prior needs the IMU
  EXPECT_LT(RmsPositionError(g, d), 0.2);
  // Speed-bias blocks are not estimated without the IMU.
  EXPECT_EQ(g.State(10).v, d.initial[10].v);
}

TEST(KeyFrameGraph, WithoutPriorAndGnssTheFirstPoseHoldsTheGauge) {
  const SimulatedDrive d = SimulateDrive(SmallDrive(40));
  KeyFrameGraphConfig c = ConfigFor(d.options);
  c.use.prior = false;
  c.use.gnss = false;
  c.use.imu = false;
  KeyFrameGraph g(c);
  for (int k = 0; k < 40; ++k) AddToGraph(d, k, g);
  const SE3 first = g.Pose(0);
  const SolveReport r = g.Optimize();
  ASSERT_EQ(r.notes.size(), 1u);
  EXPECT_NE(r.notes[0].find("gauge"), std::string::npos);
  EXPECT_EQ(g.Pose(0).p, first.p);
  EXPECT_EQ(r.edges, 39);
}

/// A wheel-shaped factor whose residual is NaN.
class NanWheelFactor final : public ceres::SizedCostFunction<3, 7, 9, 7> {
 public:
  bool Evaluate(double const* const*, double* residuals, double**) const override {
    residuals[0] = residuals[1] = residuals[2] = std::nan("");
    return true;
  }
};

TEST(KeyFrameGraph, NonFiniteResidualStopsTheSolveNamingTheFactor) {
  const SimulatedDrive d = SimulateDrive(SmallDrive(10));
  KeyFrameGraph g(ConfigFor(d.options));
  for (int k = 0; k < 10; ++k) AddToGraph(d, k, g);
  int calls = 0;
  g.AddWheelFactor(3, 4, std::make_unique<NanWheelFactor>(),
                   [&calls](const double*, const double*) {
                     ++calls;
                     return false;
                   });
  try {
    g.Optimize();
    FAIL() << "expected NumericError";
  } catch (const NumericError& e) {
    EXPECT_NE(std::string(e.what()).find("wheel factor 3 -> 4"), std::string::npos) << e.what();
  }
  EXPECT_EQ(calls, 1);
}

TEST(KeyFrameGraph, BadFactorsAreRejected) {
  const SimulatedDrive d = SimulateDrive(SmallDrive(5));
  KeyFrameGraph g(ConfigFor(d.options));
  for (int k = 0; k < 5; ++k) AddToGraph(d, k, g);
  EXPECT_THROW(g.AddLidarOdometry(3, 9, SE3::Identity(), Matrix6d::Identity()), Error);
  EXPECT_THROW(g.AddGnss(1, Eigen::Vector3d::Zero(), -Eigen::Matrix3d::Identity()), NumericError);
  EXPECT_THROW(
      g.AddWheelFactor(1, 2, std::make_unique<RelativePoseFactor>(RelativePoseMeasurement{})),
      Error);
  NavState late = d.initial[2];
  EXPECT_THROW(g.AddKeyFrame(late), Error);  // stamp not after the last key frame
  KeyFrameGraphConfig c;
  c.optimize_every = 0;
  EXPECT_THROW(KeyFrameGraph{c}, ConfigError);
}

TEST(KeyFrameGraph, MarginalCovariancesAreSymmetricPositiveDefinite) {
  const SimulatedDrive d = SimulateDrive(SmallDrive(60));
  KeyFrameGraph g(ConfigFor(d.options));
  for (int k = 0; k < 60; ++k) AddToGraph(d, k, g);
  g.Optimize(SolveKind::kBatch);
  const std::vector<Matrix6d> cov = g.PoseCovariances({0, 30, 59});
  ASSERT_EQ(cov.size(), 3u);
  for (const Matrix6d& c : cov) {
    EXPECT_LT((c - c.transpose()).norm(), 1e-12 * c.norm());
    EXPECT_GT(Eigen::SelfAdjointEigenSolver<Matrix6d>(c).eigenvalues().minCoeff(), 0.0);
  }
  // The first pose carries the tight prior (1 cm, 1 mrad).
  EXPECT_LT(std::sqrt(cov[0](0, 0)), 0.011);
  EXPECT_LT(std::sqrt(cov[0](3, 3)), 0.0011);
}

TEST(KeyFrameGraph, ImuFactorsAreRelinearizedWhenTheBiasMoves) {
  SimulatedDriveOptions o = SmallDrive(40);
  o.true_ba = Eigen::Vector3d(0.2, -0.1, 0.1);  // far past the 0.05 m/s^2 re-integration threshold
  const SimulatedDrive d = SimulateDrive(o);
  KeyFrameGraph g(ConfigFor(o));
  for (int k = 0; k < 40; ++k) AddToGraph(d, k, g);
  g.Optimize();
  const SolveReport second = g.Optimize();
  EXPECT_GT(second.relinearized_imu_factors, 0);
}

}  // namespace
}  // namespace fusemap
