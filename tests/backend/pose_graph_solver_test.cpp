// Pose-graph optimization: a small graph with a known answer, the automatic gauge fix, a non-finite
// residual named, and the parking-garage benchmark's final chi^2.
#include "fusemap/backend/pose_graph_solver.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "fusemap/core/error.h"
#include "fusemap/core/so3.h"
#include "fusemap/io/g2o.h"
#include "test_support.h"

namespace fusemap {
namespace {

/// A ring of n poses with exact relative measurements and perturbed vertices.
PoseGraph Ring(int n, double perturb, uint32_t seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> g(0.0, perturb);
  std::vector<SE3> truth;
  for (int k = 0; k < n; ++k) {
    const double a = 2 * M_PI * k / n;
    truth.emplace_back(Eigen::Quaterniond(Eigen::AngleAxisd(a, Eigen::Vector3d::UnitZ())),
                       Eigen::Vector3d(10 * std::cos(a), 10 * std::sin(a), 0.5 * std::sin(3 * a)));
  }
  PoseGraph graph;
  for (int k = 0; k < n; ++k) {
    graph.vertices[k] = RetractRight(
        truth[k], (Vector6d() << g(rng), g(rng), g(rng), g(rng), g(rng), g(rng)).finished());
  }
  graph.vertices[0] = truth[0];
  for (int k = 0; k < n; ++k) {
    PoseGraphEdge e;
    e.from = k;
    e.to = (k + 1) % n;
    e.T_from_to = truth[e.from].Inverse() * truth[e.to];
    e.information = Matrix6d::Identity() * 10.0;
    graph.edges.push_back(e);
  }
  return graph;
}

TEST(PoseGraphSolver, RecoversAnExactRingAndFixesTheGauge) {
  PoseGraph graph = Ring(30, 0.1, 1);
  const PoseGraph truth_graph = Ring(30, 0.0, 1);
  const PoseGraphResult r = SolvePoseGraph(graph);
  EXPECT_EQ(r.num_vertices, 30);
  EXPECT_EQ(r.num_edges, 30);
  ASSERT_EQ(r.notes.size(), 1u);
  EXPECT_NE(r.notes[0].find("gauge fixed at vertex 0"), std::string::npos);
  EXPECT_GT(r.initial_chi2, 1.0);
  EXPECT_LT(r.final_chi2, 1e-12);
  EXPECT_NEAR(r.final_chi2, PoseGraphChi2(graph), 1e-12);
  for (int k = 0; k < 30; ++k) {
    EXPECT_LT((graph.vertices.at(k).p - truth_graph.vertices.at(k).p).norm(), 1e-6) << k;
  }
}

TEST(PoseGraphSolver, ReportedChi2IsG2oChi2) {
  PoseGraph graph = Ring(20, 0.2, 2);
  graph.fixed.insert(0);
  graph.edges[3].T_from_to.p +=
      Eigen::Vector3d(0.3, 0, 0);  // an inconsistent edge: chi2 > 0 at the end
  const double chi2_before = PoseGraphChi2(graph);
  const PoseGraphResult r = SolvePoseGraph(graph);
  EXPECT_TRUE(r.notes.empty());
  EXPECT_NEAR(r.initial_chi2, chi2_before, 1e-9 * chi2_before);
  EXPECT_NEAR(r.final_chi2, PoseGraphChi2(graph), 1e-9);
  EXPECT_GT(r.final_chi2, 1e-5);
}

TEST(PoseGraphSolver, NonFiniteResidualNamesTheEdge) {
  PoseGraph graph = Ring(10, 0.0, 3);
  graph.edges[4].line = 42;
  graph.vertices[5].p.x() = std::nan("");
  try {
    SolvePoseGraph(graph);
    FAIL() << "expected NumericError";
  } catch (const NumericError& e) {
    EXPECT_NE(std::string(e.what()).find("EDGE_SE3:QUAT 4 -> 5 (line 42)"), std::string::npos)
        << e.what();
  }
}

TEST(PoseGraphSolver, ParkingGarageReachesTheReferenceChi2) {
  FUSEMAP_REQUIRE_DATA("posegraph/parking-garage.g2o");
  PoseGraph graph = ReadG2o((test::DataDir() / "posegraph/parking-garage.g2o").string());
  const PoseGraphResult r = SolvePoseGraph(graph);
  EXPECT_NEAR(r.final_chi2, 1.2387, 1.2387e-3);
  EXPECT_NEAR(PoseGraphChi2(graph), r.final_chi2, 1e-6 * r.final_chi2);
}

}  // namespace
}  // namespace fusemap
