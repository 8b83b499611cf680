// fusemap's own Levenberg-Marquardt (SparseLm) against ceres::Solve on the same small problems:
// the same final cost, robust losses, constant blocks, every factorization, and a residual that
// turns non-finite during the solve named by its index.
#include "fusemap/backend/sparse_lm.h"

#include <ceres/loss_function.h>
#include <ceres/problem.h>
#include <ceres/sized_cost_function.h>
#include <ceres/solver.h>
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <random>

#include "fusemap/backend/pose_graph.h"
#include "fusemap/backend/solver_options.h"
#include "fusemap/core/error.h"
#include "fusemap/factors/g2o_se3_factor.h"
#include "fusemap/factors/pose_manifold.h"
#include "fusemap/factors/sqrt_information.h"

namespace fusemap {
namespace {

/// A noisy 3-D pose graph: a ring with loop chords, a few gross outliers, perturbed vertices.
struct Graph {
  std::vector<std::array<double, 7>> poses;
  std::vector<std::unique_ptr<G2oSe3Factor>> factors;
  std::vector<std::pair<int, int>> edges;
};

Graph MakeGraph(int n, uint32_t seed, int outliers) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> g(0.0, 1.0);
  std::vector<SE3> truth;
  for (int k = 0; k < n; ++k) {
    const double a = 2 * M_PI * k / n;
    truth.emplace_back(Eigen::Quaterniond(Eigen::AngleAxisd(a, Eigen::Vector3d::UnitZ())),
                       Eigen::Vector3d(5 * std::cos(a), 5 * std::sin(a), 0.3 * std::sin(2 * a)));
  }
  auto noise = [&](double s) {
    return (Vector6d() << s * g(rng), s * g(rng), s * g(rng), 0.1 * s * g(rng), 0.1 * s * g(rng),
            0.1 * s * g(rng))
        .finished();
  };
  Graph graph;
  for (int k = 0; k < n; ++k) {
    graph.poses.emplace_back();
    PoseToArray(RetractRight(truth[k], noise(0.2)), graph.poses.back().data());
  }
  auto add = [&](int i, int j, const SE3& T) {
    const Matrix6d info = Matrix6d::Identity() * 20.0;
    graph.factors.push_back(
        std::make_unique<G2oSe3Factor>(T, SqrtInformationFromInformation<6>(info, "edge")));
    graph.edges.emplace_back(i, j);
  };
  for (int k = 0; k < n; ++k)
    add(k, (k + 1) % n, RetractRight(truth[k].Inverse() * truth[(k + 1) % n], noise(0.02)));
  for (int k = 0; k + 5 < n; k += 3)
    add(k, k + 5, RetractRight(truth[k].Inverse() * truth[k + 5], noise(0.02)));
  for (int o = 0; o < outliers; ++o)
    add(o, n / 2 + o, RetractRight(truth[o].Inverse() * truth[n / 2 + o], noise(1.0)));
  return graph;
}

struct Solved {
  double initial_cost, final_cost;
  std::vector<std::array<double, 7>> poses;
  std::string linear_solver = {};
};

Solved SolveWithCeres(Graph graph, const ceres::LossFunction* loss, const std::vector<int>& fixed,
                      double function_tolerance = 1e-6) {
  PoseManifold manifold;
  ceres::Problem::Options po;
  po.cost_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  po.loss_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  po.manifold_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  ceres::Problem problem(po);
  for (size_t e = 0; e < graph.edges.size(); ++e) {
    problem.AddResidualBlock(graph.factors[e].get(), const_cast<ceres::LossFunction*>(loss),
                             graph.poses[graph.edges[e].first].data(),
                             graph.poses[graph.edges[e].second].data());
  }
  for (auto& p : graph.poses) problem.SetManifold(p.data(), &manifold);
  for (const int k : fixed) problem.SetParameterBlockConstant(graph.poses[k].data());
  SolverSettings s;
  s.num_threads = 1;
  s.solver = "ceres";
  s.function_tolerance = function_tolerance;
  ceres::Solver::Summary summary;
  ceres::Solve(MakeSolverOptions(s), &problem, &summary);
  EXPECT_EQ(summary.termination_type, ceres::CONVERGENCE) << summary.message;
  return {summary.initial_cost, summary.final_cost, graph.poses};
}

Solved SolveWithSparseLm(Graph graph, const ceres::LossFunction* loss,
                         const std::vector<int>& fixed,
                         SparseLmOptions options = MakeSparseLmOptions(SolverSettings{})) {
  PoseManifold manifold;
  SparseLm lm;
  for (auto& p : graph.poses) lm.AddParameterBlock(p.data(), 7, &manifold);
  for (const int k : fixed) lm.SetParameterBlockConstant(k);
  for (size_t e = 0; e < graph.edges.size(); ++e) {
    lm.AddResidualBlock(graph.factors[e].get(), loss,
                        {graph.edges[e].first, graph.edges[e].second});
  }
  const SparseLmSummary summary = lm.Solve(options);
  EXPECT_EQ(summary.termination, SparseLmSummary::Termination::kConvergence) << summary.message;
  EXPECT_EQ(summary.failed_residual, -1);
  return {summary.initial_cost, summary.final_cost, graph.poses, summary.linear_solver};
}

TEST(SparseLm, ReachesCeresCostOnAPoseGraph) {
  const Solved c = SolveWithCeres(MakeGraph(60, 1, 0), nullptr, {0});
  EXPECT_GT(c.initial_cost, 10 * c.final_cost);
  // With Ceres' rules alone (damped start, no step extension) the solver takes Ceres' steps; by
  // default (Gauss-Newton first) it stops elsewhere on the same flat minimum.
  SparseLmOptions as_ceres = MakeSparseLmOptions(SolverSettings{});
  as_ceres.gauss_newton_first = false;
  as_ceres.max_step_extension = 1.0;
  for (const SparseLmOptions& o : {as_ceres, MakeSparseLmOptions(SolverSettings{})}) {
    const Solved f = SolveWithSparseLm(MakeGraph(60, 1, 0), nullptr, {0}, o);
    EXPECT_NEAR(f.initial_cost, c.initial_cost, 1e-12 * c.initial_cost);
    EXPECT_NEAR(f.final_cost, c.final_cost, 1e-6 * c.final_cost);
    const double tolerance = o.gauss_newton_first ? 1e-3 : 1e-4;
    for (size_t k = 0; k < c.poses.size(); ++k) {
      for (int i = 0; i < 3; ++i) EXPECT_NEAR(f.poses[k][i], c.poses[k][i], tolerance) << k;
    }
  }
}

TEST(SparseLm, EveryFactorizationAndReusedFactorsReachTheSameCost) {
  const Solved c = SolveWithCeres(MakeGraph(40, 2, 0), nullptr, {0});
  for (const SparseFactorization fz :
       {SparseFactorization::kCholmodAuto, SparseFactorization::kCholmodSupernodal,
        SparseFactorization::kCholmodSimplicial, SparseFactorization::kEigenSimplicial}) {
    for (const bool reuse : {false, true}) {
      SparseLmOptions o = MakeSparseLmOptions(SolverSettings{});
      o.factorization = fz;
      o.reuse_factorization = reuse;
      const Solved f = SolveWithSparseLm(MakeGraph(40, 2, 0), nullptr, {0}, o);
      EXPECT_NEAR(f.final_cost, c.final_cost, 1e-6 * c.final_cost)
          << static_cast<int>(fz) << " " << reuse;
    }
  }
}

TEST(SparseLm, FactorizationByFillPicksByFlopsPerNonzero) {
  const Solved c = SolveWithCeres(MakeGraph(40, 2, 0), nullptr, {0});
  SparseLmOptions o = MakeSparseLmOptions(SolverSettings{});
  o.factorization = SparseFactorization::kByFill;
  // Small systems stay simplicial without a look at the fill.
  Solved f = SolveWithSparseLm(MakeGraph(40, 2, 0), nullptr, {0}, o);
  EXPECT_EQ(f.linear_solver, "eigen_simplicial");
  EXPECT_NEAR(f.final_cost, c.final_cost, 1e-6 * c.final_cost);
  o.by_fill_min_variables = 0;
  o.supernodal_flops_per_nonzero = 0.0;
  f = SolveWithSparseLm(MakeGraph(40, 2, 0), nullptr, {0}, o);
  EXPECT_EQ(f.linear_solver, "cholmod_supernodal");
  EXPECT_NEAR(f.final_cost, c.final_cost, 1e-6 * c.final_cost);
  o.supernodal_flops_per_nonzero = 1e12;
  f = SolveWithSparseLm(MakeGraph(40, 2, 0), nullptr, {0}, o);
  EXPECT_EQ(f.linear_solver, "eigen_simplicial");
  SolverSettings s;
  s.sparse_library = "auto";
  EXPECT_EQ(MakeSparseLmOptions(s).factorization, SparseFactorization::kByFill);
  s.sparse_library = "metis";
  EXPECT_THROW(s.Validate("solver"), ConfigError);
}

TEST(SparseLm, RobustLossAsCeresAppliesIt) {
  ceres::CauchyLoss cauchy(1.0);
  ceres::HuberLoss huber(0.5);
  SolverSettings tight;
  tight.function_tolerance = 1e-10;  // both run to the minimum, whatever path they take
  for (const ceres::LossFunction* loss : {static_cast<const ceres::LossFunction*>(&cauchy),
                                          static_cast<const ceres::LossFunction*>(&huber)}) {
    const Solved c = SolveWithCeres(MakeGraph(50, 3, 4), loss, {0}, tight.function_tolerance);
    const Solved f = SolveWithSparseLm(MakeGraph(50, 3, 4), loss, {0}, MakeSparseLmOptions(tight));
    EXPECT_NEAR(f.initial_cost, c.initial_cost, 1e-12 * c.initial_cost);
    EXPECT_NEAR(f.final_cost, c.final_cost, 1e-6 * c.final_cost);
  }
  // Without the loss the outliers pull the solution: a different, larger cost under Cauchy.
  const Solved plain = SolveWithSparseLm(MakeGraph(50, 3, 4), nullptr, {0});
  EXPECT_GT(plain.final_cost, SolveWithSparseLm(MakeGraph(50, 3, 4), &cauchy, {0}).final_cost);
}

TEST(SparseLm, ConstantBlocksStayFixed) {
  Graph graph = MakeGraph(30, 4, 0);
  const std::array<double, 7> first = graph.poses[0], middle = graph.poses[15];
  const Solved c = SolveWithCeres(MakeGraph(30, 4, 0), nullptr, {0, 15});
  const Solved f = SolveWithSparseLm(std::move(graph), nullptr, {0, 15});
  EXPECT_EQ(f.poses[0], first);
  EXPECT_EQ(f.poses[15], middle);
  EXPECT_NE(f.poses[1], MakeGraph(30, 4, 0).poses[1]);
  EXPECT_NEAR(f.final_cost, c.final_cost, 1e-6 * c.final_cost);
}

/// A 1-D residual x - 3 that turns NaN once x passes 1: the solve has to stop and name it.
class NanPastOne final : public ceres::SizedCostFunction<1, 1> {
 public:
  bool Evaluate(double const* const* p, double* r, double** j) const override {
    r[0] = p[0][0] > 1.0 ? std::nan("") : p[0][0] - 3.0;
    if (j && j[0]) j[0][0] = 1.0;
    return true;
  }
};
class Linear final : public ceres::SizedCostFunction<1, 1> {
 public:
  bool Evaluate(double const* const* p, double* r, double** j) const override {
    r[0] = 0.1 * (p[0][0] - 3.0);
    if (j && j[0]) j[0][0] = 0.1;
    return true;
  }
};

TEST(SparseLm, NonFiniteResidualIsNamedOrRejected) {
  // At the start: a failure naming residual 1.
  {
    double x = 2.0;
    Linear lin;
    NanPastOne nan;
    SparseLm lm;
    const int b = lm.AddParameterBlock(&x, 1);
    lm.AddResidualBlock(&lin, nullptr, {b});
    lm.AddResidualBlock(&nan, nullptr, {b});
    const SparseLmSummary s = lm.Solve(SparseLmOptions{});
    EXPECT_EQ(s.termination, SparseLmSummary::Termination::kFailure);
    EXPECT_EQ(s.failed_residual, 1);
  }
  // Later: trial points past x = 1 are rejected as Ceres does; the solve stays finite below 1.
  {
    double x = 0.0;
    NanPastOne nan;
    SparseLm lm;
    const int b = lm.AddParameterBlock(&x, 1);
    lm.AddResidualBlock(&nan, nullptr, {b});
    const SparseLmSummary s = lm.Solve(SparseLmOptions{});
    EXPECT_TRUE(std::isfinite(s.final_cost));
    EXPECT_LE(x, 1.0);
    EXPECT_EQ(s.failed_residual, -1);
  }
}

TEST(SparseLm, RejectsMismatchedBlocks) {
  double x[7] = {0, 0, 0, 0, 0, 0, 1};
  double y = 0.0;
  Linear lin;
  SparseLm lm;
  const int b = lm.AddParameterBlock(x, 7);
  EXPECT_THROW(lm.AddResidualBlock(&lin, nullptr, {b}), Error);
  EXPECT_THROW(lm.AddResidualBlock(&lin, nullptr, {5}), Error);
  const int c = lm.AddParameterBlock(&y, 1);
  EXPECT_NO_THROW(lm.AddResidualBlock(&lin, nullptr, {c}));
  PoseManifold manifold;
  EXPECT_THROW(lm.AddParameterBlock(&y, 1, &manifold), Error);
}

}  // namespace
}  // namespace fusemap
