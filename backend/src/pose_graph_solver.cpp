#include "fusemap/backend/pose_graph_solver.h"

#include <ceres/problem.h>

#include <array>
#include <chrono>
#include <cmath>
#include <memory>

#include "fusemap/backend/sparse_lm.h"
#include "fusemap/core/error.h"
#include "fusemap/factors/g2o_se3_factor.h"
#include "fusemap/factors/pose_manifold.h"
#include "fusemap/factors/sqrt_information.h"

namespace fusemap {
namespace {

std::string EdgeName(const PoseGraphEdge& e) {
  std::string s = "EDGE_SE3:QUAT " + std::to_string(e.from) + " -> " + std::to_string(e.to);
  if (e.line > 0) s += " (line " + std::to_string(e.line) + ")";
  return s;
}

}  // namespace

SolverSettings PoseGraphSolverSettings() {
  SolverSettings s;
  s.function_tolerance = 1e-5;
  return s;
}

PoseGraphResult SolvePoseGraph(PoseGraph& graph, const SolverSettings& settings) {
  settings.Validate("posegraph");
  const auto t0 = std::chrono::steady_clock::now();
  PoseGraphResult result;
  result.num_vertices = static_cast<int>(graph.vertices.size());
  result.num_edges = static_cast<int>(graph.edges.size());

  // Parameter blocks in id order; an index from id to block.
  std::vector<std::array<double, 7>> blocks;
  std::map<int, int> index;
  blocks.reserve(graph.vertices.size());
  for (const auto& [id, T] : graph.vertices) {
    index[id] = static_cast<int>(blocks.size());
    blocks.emplace_back();
    PoseToArray(T, blocks.back().data());
  }

  PoseManifold manifold;
  std::vector<std::unique_ptr<G2oSe3Factor>> factors;
  factors.reserve(graph.edges.size());
  for (const PoseGraphEdge& e : graph.edges) {
    const Matrix6d L = SqrtInformationFromInformation<6>(e.information, EdgeName(e));
    factors.push_back(std::make_unique<G2oSe3Factor>(e.T_from_to, L));
    const double* params[2] = {blocks[index.at(e.from)].data(), blocks[index.at(e.to)].data()};
    Vector6d r;
    if (!factors.back()->Evaluate(params, r.data(), nullptr) || !r.allFinite()) {
      throw NumericError(EdgeName(e) + ": residual is not finite at the initial poses");
    }
  }
  // Blocks that carry an edge; FIX vertices, or else the first vertex, are held constant.
  std::vector<char> used(blocks.size(), 0);
  for (const PoseGraphEdge& e : graph.edges) used[index.at(e.from)] = used[index.at(e.to)] = 1;
  std::vector<char> constant(blocks.size(), 0);
  for (const int id : graph.fixed) constant[index.at(id)] = 1;
  result.num_fixed = static_cast<int>(graph.fixed.size());
  if (graph.fixed.empty() && !graph.vertices.empty()) {
    constant[0] = 1;
    result.num_fixed = 1;
    result.notes.push_back("no FIX vertex: gauge fixed at vertex " +
                           std::to_string(graph.vertices.begin()->first));
  }

  if (graph.edges.empty()) {
    result.converged = true;
    result.termination = "no edges";
  } else if (settings.solver == "ceres") {
    ceres::Problem::Options problem_options;
    problem_options.manifold_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
    problem_options.cost_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
    ceres::Problem problem(problem_options);
    for (size_t k = 0; k < graph.edges.size(); ++k) {
      const PoseGraphEdge& e = graph.edges[k];
      problem.AddResidualBlock(factors[k].get(), nullptr, blocks[index.at(e.from)].data(),
                               blocks[index.at(e.to)].data());
    }
    for (size_t b = 0; b < blocks.size(); ++b) {
      if (!used[b]) continue;
      problem.SetManifold(blocks[b].data(), &manifold);
      if (constant[b]) problem.SetParameterBlockConstant(blocks[b].data());
    }
    ceres::Solver::Summary summary;
    ceres::Solve(MakeSolverOptions(settings), &problem, &summary);
    result.iterations = static_cast<int>(summary.iterations.size()) - 1;
    result.initial_chi2 = 2.0 * summary.initial_cost;
    result.final_chi2 = 2.0 * summary.final_cost;
    result.converged = summary.termination_type == ceres::CONVERGENCE;
    result.termination = summary.message;
    result.linear_solver_time_s = summary.linear_solver_time_in_seconds;
    result.evaluation_time_s =
        summary.residual_evaluation_time_in_seconds + summary.jacobian_evaluation_time_in_seconds;
    if (summary.termination_type == ceres::FAILURE || !std::isfinite(summary.final_cost)) {
      throw NumericError("pose-graph solve failed: " + summary.message);
    }
  } else {
    SparseLm lm;
    for (size_t b = 0; b < blocks.size(); ++b) {
      lm.AddParameterBlock(blocks[b].data(), 7, &manifold);
      if (constant[b]) lm.SetParameterBlockConstant(static_cast<int>(b));
    }
    for (size_t k = 0; k < graph.edges.size(); ++k) {
      const PoseGraphEdge& e = graph.edges[k];
      lm.AddResidualBlock(factors[k].get(), nullptr, {index.at(e.from), index.at(e.to)});
    }
    // Pose graphs converge linearly in their tail, where H changes little from one iteration to
    // the next: the step comes from a few conjugate-gradient iterations preconditioned with an
    // earlier factorization, and H is factored anew only when those do not reach 1e-2.
    SparseLmOptions options = MakeSparseLmOptions(settings);
    options.reuse_factorization = true;
    options.pcg_tolerance = 1e-2;
    const SparseLmSummary summary = lm.Solve(options);
    if (summary.failed_residual >= 0) {
      throw NumericError(EdgeName(graph.edges[static_cast<size_t>(summary.failed_residual)]) +
                         ": residual is not finite during the solve");
    }
    if (summary.termination == SparseLmSummary::Termination::kFailure ||
        !std::isfinite(summary.final_cost)) {
      throw NumericError("pose-graph solve failed: " + summary.message);
    }
    result.iterations = summary.iterations;
    result.initial_chi2 = 2.0 * summary.initial_cost;
    result.final_chi2 = 2.0 * summary.final_cost;
    result.converged = summary.termination == SparseLmSummary::Termination::kConvergence;
    result.termination = summary.message;
    result.linear_solver_time_s = summary.linear_solver_time_s;
    result.evaluation_time_s = summary.evaluation_time_s;
    result.factorizations = summary.factorizations;
    result.cg_iterations = summary.pcg_iterations;
  }

  for (const auto& [id, k] : index) graph.vertices[id] = PoseFromArray(blocks[k].data());
  result.wall_time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return result;
}

}  // namespace fusemap
