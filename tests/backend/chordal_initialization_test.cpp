// The chordal start: exact rotations and translations from noise-free measurements whatever the
// given poses, and the automatic choice (the lower cost of the given and the chordal start).
#include "fusemap/backend/chordal_initialization.h"

#include <gtest/gtest.h>

#include <random>

#include "fusemap/backend/pose_graph_solver.h"
#include "fusemap/core/so3.h"

namespace fusemap {
namespace {

/// Random poses (large rotations) joined by a chain and chords, measured without noise; the
/// given poses are all identity except vertex 0, which is FIX at its true pose.
PoseGraph NoiseFreeGraph(std::vector<SE3>* truth) {
  std::mt19937 rng(11);
  std::normal_distribution<double> g(0.0, 1.0);
  PoseGraph graph;
  const int n = 12;
  for (int k = 0; k < n; ++k) {
    const Eigen::Vector3d phi(2.0 * g(rng), 2.0 * g(rng), 2.0 * g(rng));
    truth->emplace_back(so3::ExpQ(phi), Eigen::Vector3d(5 * g(rng), 5 * g(rng), g(rng)));
    graph.vertices[k] = k == 0 ? truth->back() : SE3::Identity();
  }
  Matrix6d info = Matrix6d::Identity();
  info.bottomRightCorner<3, 3>() *= 400.0;
  auto add = [&](int i, int j) {
    PoseGraphEdge e;
    e.from = i;
    e.to = j;
    e.T_from_to = (*truth)[i].Inverse() * (*truth)[j];
    e.information = info;
    graph.edges.push_back(e);
  };
  for (int k = 0; k + 1 < n; ++k) add(k, k + 1);
  for (int k = 0; k + 4 < n; k += 2) add(k, k + 4);
  graph.fixed.insert(0);
  return graph;
}

TEST(ChordalInitialization, RecoversNoiseFreeRotationsAndTranslationsExactly) {
  std::vector<SE3> truth;
  const PoseGraph graph = NoiseFreeGraph(&truth);
  const std::map<int, SE3> poses = ChordalInitialization(graph, graph.fixed);
  ASSERT_EQ(poses.size(), truth.size());
  for (const auto& [id, T] : poses) {
    // Exact up to the weak prior toward the given poses (1e-12 of the edge weight) and rounding.
    EXPECT_LT(so3::LogQ(truth[id].q.conjugate() * T.q).norm(), 1e-9) << id;
    EXPECT_LT((truth[id].p - T.p).norm(), 1e-8) << id;
  }
}

TEST(ChordalInitialization, AutomaticStartKeepsTheLowerCost) {
  std::vector<SE3> truth;
  PoseGraph far = NoiseFreeGraph(&truth);
  const PoseGraphResult r = SolvePoseGraph(far);
  EXPECT_EQ(r.start, "chordal");
  EXPECT_LT(r.chordal_chi2, 1e-9 * r.given_chi2);
  EXPECT_LT(r.final_chi2, 1e-12);

  // Started at the truth, the given poses cost nothing: kept without computing the chordal start.
  PoseGraph at_truth = NoiseFreeGraph(&truth);
  for (auto& [id, T] : at_truth.vertices) T = truth[id];
  const PoseGraphResult kept = SolvePoseGraph(at_truth);
  EXPECT_EQ(kept.start, "given");
  EXPECT_LT(kept.given_chi2, 1e-20);
  EXPECT_EQ(kept.chordal_chi2, 0.0);  // not computed

  // Forced, the chordal start is used even though the given one is as good.
  PoseGraphSolveOptions chordal;
  chordal.start = PoseGraphStart::kChordal;
  PoseGraph forced = at_truth;
  const PoseGraphResult c = SolvePoseGraph(forced, chordal);
  EXPECT_EQ(c.start, "chordal");
  EXPECT_LT(c.chordal_chi2, 1e-12);

  PoseGraphSolveOptions given;
  given.start = PoseGraphStart::kGiven;
  PoseGraph plain = NoiseFreeGraph(&truth);
  EXPECT_EQ(SolvePoseGraph(plain, given).start, "given");
}

}  // namespace
}  // namespace fusemap
