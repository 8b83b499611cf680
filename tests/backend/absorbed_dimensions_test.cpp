// The per-type redundancy of graphs whose only hold on the gauge is a loose prior: against a
// dense SVD of the Jacobian and against the closed form, and unchanged by a 1e-12 relative
// change of the inputs.
#include "fusemap/backend/absorbed_dimensions.h"

#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cstdio>
#include <random>

#include "fusemap/backend/keyframe_graph.h"
#include "fusemap/core/so3.h"

namespace fusemap {
namespace {

constexpr int kBlocks = 12;      // 3-vectors x_0 .. x_11
constexpr double kLoose = 1e-6;  // the prior's whitening: sigma 1e6

/// A linear whitened graph: "step" rows W (x_{i+1} - x_i), "loop" rows W (x_j - x_i), a prior
/// kLoose * x_0. Each W is random with entries up to 1e3, scaled by (1 + eps * sign); the
/// relative rows leave the common translation (the gauge) to the prior alone.
struct LinearGraph {
  Eigen::MatrixXd J;
  std::map<std::string, std::vector<int>> rows_of;

  explicit LinearGraph(double eps) {
    std::mt19937 rng(7);
    std::uniform_real_distribution<double> u(-1.0, 1.0);
    std::vector<std::pair<int, int>> edges;
    for (int i = 0; i + 1 < kBlocks; ++i) edges.emplace_back(i, i + 1);
    const std::vector<std::pair<int, int>> loops = {{0, 5}, {2, 9}, {4, 11}, {1, 7}};
    edges.insert(edges.end(), loops.begin(), loops.end());
    J = Eigen::MatrixXd::Zero(3 * static_cast<int>(edges.size()) + 3, 3 * kBlocks);
    int row = 0;
    for (size_t e = 0; e < edges.size(); ++e, row += 3) {
      Eigen::Matrix3d W = Eigen::Matrix3d::Identity() * 3.0;
      for (int a = 0; a < 3; ++a) {
        for (int b = 0; b < 3; ++b) W(a, b) += u(rng);
      }
      W *= std::pow(10.0, 3.0 * (0.5 + 0.5 * u(rng)));  // 1 .. 1e3
      W *= 1.0 + eps * (u(rng) > 0.0 ? 1.0 : -1.0);
      J.block<3, 3>(row, 3 * edges[e].second) = W;
      J.block<3, 3>(row, 3 * edges[e].first) = -W;
      auto& rows = rows_of[e < kBlocks - 1 ? "step" : "loop"];
      for (int n = 0; n < 3; ++n) rows.push_back(row + n);
    }
    J.block<3, 3>(row, 0) = kLoose * Eigen::Matrix3d::Identity();
    for (int n = 0; n < 3; ++n) rows_of["prior"].push_back(row + n);
  }

  std::map<std::string, double> Computed() const {
    std::vector<bool> held(static_cast<size_t>(J.cols()), false);
    for (int c = 0; c < 3; ++c) held[static_cast<size_t>(c)] = true;  // the prior's block
    return AbsorbedDimensions(J.sparseView(), rows_of, held);
  }

  /// The diagonal of the hat matrix from a dense SVD of J (full column rank).
  std::map<std::string, double> BySvd() const {
    const Eigen::JacobiSVD<Eigen::MatrixXd> svd(J, Eigen::ComputeThinU);
    const Eigen::VectorXd leverage = svd.matrixU().rowwise().squaredNorm();
    std::map<std::string, double> a;
    for (const auto& [name, rows] : rows_of) {
      for (const int r : rows) a[name] += leverage(r);
    }
    return a;
  }
};

TEST(AbsorbedDimensions, LoosePriorMatchesDenseSvdAndIgnoresRounding) {
  const LinearGraph graph(0.0), perturbed(1e-12);
  const auto computed = graph.Computed();
  const auto svd = graph.BySvd();
  const auto again = perturbed.Computed();
  // 36 parameters: the prior's 3 rows take the gauge whole, the 45 relative rows the other 33.
  EXPECT_NEAR(svd.at("prior"), 3.0, 1e-9);
  EXPECT_NEAR(svd.at("step") + svd.at("loop"), 33.0, 1e-9);
  for (const auto& [name, a] : svd) {
    EXPECT_NEAR(computed.at(name), a, 1e-9) << name;
    EXPECT_NEAR(again.at(name), computed.at(name), 1e-9) << name;
  }
}

// Combinations of rows: for each edge's 3 rows a weight W = B B^T, and the figure tr(B^T A B)
// (A the edge's block of the hat matrix) against the dense SVD, exact (few combinations) and
// by the Hutchinson estimate (more than exact_rows of them); single rows with weight 1 are the
// plain groups' figures to the bit.
TEST(AbsorbedDimensions, RowCombinationsMatchTheWeightedTraceOfTheHatMatrix) {
  const LinearGraph graph(0.0);
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::map<std::string, std::vector<RowCombination>> combinations;
  double expected = 0.0;
  const Eigen::JacobiSVD<Eigen::MatrixXd> svd(graph.J, Eigen::ComputeThinU);
  const Eigen::MatrixXd hat = svd.matrixU() * svd.matrixU().transpose();
  const std::vector<int>& steps = graph.rows_of.at("step");
  for (size_t e = 0; e + 2 < steps.size(); e += 3) {
    Eigen::Matrix3d B;
    for (int a = 0; a < 3; ++a) {
      for (int b = 0; b < 3; ++b) B(a, b) = u(rng);
    }
    const int r0 = steps[e];
    expected += (B.transpose() * hat.block<3, 3>(r0, r0) * B).trace();
    for (int c = 0; c < 3; ++c) {
      RowCombination comb;
      for (int n = 0; n < 3; ++n) comb.emplace_back(r0 + n, B(n, c));
      combinations["weighted"].push_back(comb);
    }
  }
  for (const auto& [name, rows] : graph.rows_of) {
    for (const int r : rows) combinations[name].push_back({{r, 1.0}});
  }
  std::vector<bool> held(static_cast<size_t>(graph.J.cols()), false);
  for (int c = 0; c < 3; ++c) held[static_cast<size_t>(c)] = true;
  const RowMajorSparse J = graph.J.sparseView();
  const auto exact = AbsorbedDimensions(J, combinations, held);
  EXPECT_NEAR(exact.at("weighted"), expected, 1e-9 * expected);
  const auto plain = graph.Computed();
  for (const auto& [name, a] : plain) EXPECT_EQ(exact.at(name), a) << name;
  // 33 combinations above exact_rows 8: 32 seeded sign probes (measured 1.9 % off; 5 %).
  AbsorbedOptions few;
  few.exact_rows = 8;
  const auto estimated = AbsorbedDimensions(J, combinations, held, few);
  std::printf("weighted trace %.6f exact, %.6f computed, %.6f by 32 probes\n", expected,
              exact.at("weighted"), estimated.at("weighted"));
  EXPECT_NEAR(estimated.at("weighted"), expected, 0.05 * expected);
}

/// Two equal, noise-free measurements of every step (lidar odometry, external odometry) and a
/// start-pose prior of 1e4 m and 100 rad: the prior only fixes the gauge, so it keeps none of
/// its 6 dof and the two types share 6 (frames - 1) between them.
std::unique_ptr<KeyFrameGraph> TwinChain(double scale) {
  constexpr int kFrames = 17;  // 96 rows per type: the exact trace
  KeyFrameGraphConfig c;
  c.use.imu = false;
  auto graph = std::make_unique<KeyFrameGraph>(c);
  Matrix6d cov = Matrix6d::Zero();
  cov.diagonal() << Eigen::Vector3d::Constant(0.05 * 0.05), Eigen::Vector3d::Constant(1.6e-5);
  Matrix6d loose = Matrix6d::Zero();
  loose.diagonal() << Eigen::Vector3d::Constant(1e8), Eigen::Vector3d::Constant(1e4);
  std::vector<SE3> truth;
  for (int k = 0; k < kFrames; ++k) {
    truth.emplace_back(so3::ExpQ(Eigen::Vector3d(0.01 * k, 0.0, 0.05 * k)),
                       scale * Eigen::Vector3d(2.0 * k, 0.1 * k * k, 0.3));
    NavState s;
    s.t_ns = 100'000'000LL * k;
    s.p = truth.back().p;
    s.q = truth.back().q;
    graph->AddKeyFrame(s);
  }
  NavState prior;
  prior.p = truth[0].p;
  prior.q = truth[0].q;
  graph->AddPrior(0, prior, loose, Matrix9d::Identity());
  for (int k = 1; k < kFrames; ++k) {
    const SE3 step = truth[k - 1].Inverse() * truth[k];
    graph->AddLidarOdometry(k - 1, k, step, cov);
    graph->AddOdometry(k - 1, k, {step, cov});
  }
  graph->Optimize(SolveKind::kBatch);  // at the truth already: puts the factors in the problem
  return graph;
}

TEST(AbsorbedDimensions, LoosePriorKeyFrameGraphMatchesClosedForm) {
  const ConsistencyReport r = TwinChain(1.0)->Consistency();
  const ConsistencyReport p = TwinChain(1.0 + 1e-12)->Consistency();
  const auto& lidar = r.by_type.at("lidar");
  const auto& odometry = r.by_type.at("odometry");
  EXPECT_NEAR(r.by_type.at("prior").redundancy, 0.0, 1e-9);
  EXPECT_NEAR(lidar.redundancy + odometry.redundancy, 96.0, 1e-9);
  EXPECT_NEAR(lidar.redundancy, 48.0, 1e-6);  // equal Jacobians: an even split
  for (const auto& [name, c] : r.by_type) {
    EXPECT_NEAR(p.by_type.at(name).redundancy, c.redundancy, 1e-9) << name;
  }
}

}  // namespace
}  // namespace fusemap
