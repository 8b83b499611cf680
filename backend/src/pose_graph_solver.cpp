#include "fusemap/backend/pose_graph_solver.h"

#include <ceres/loss_function.h>
#include <ceres/problem.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>
#include <memory>
#include <set>

#include "fusemap/backend/chordal_initialization.h"
#include "fusemap/backend/sparse_lm.h"
#include "fusemap/core/error.h"
#include "fusemap/factors/g2o_se3_factor.h"
#include "fusemap/factors/pose_manifold.h"
#include "fusemap/factors/sqrt_information.h"
#include "pose_graph_gnc.h"

namespace fusemap {
namespace {

using Clock = std::chrono::steady_clock;

std::string EdgeName(const PoseGraphEdge& e) {
  std::string s = "EDGE_SE3:QUAT " + std::to_string(e.from) + " -> " + std::to_string(e.to);
  if (e.line > 0) s += " (line " + std::to_string(e.line) + ")";
  return s;
}

bool IsLoop(const PoseGraphEdge& e) { return std::abs(e.to - e.from) != 1; }

using gnc::WeightLoss;

/// The problem's pieces: parameter blocks in id order, one factor (and loss) per edge.
struct Problem {
  std::vector<std::array<double, 7>> blocks;
  std::map<int, int> index;
  std::vector<std::unique_ptr<G2oSe3Factor>> factors;
  std::vector<const ceres::LossFunction*> losses;
  std::unique_ptr<ceres::CauchyLoss> cauchy;
  std::vector<WeightLoss> weights;  ///< one per edge when GNC runs
  std::vector<char> used, constant;

  void SetPoses(const std::map<int, SE3>& poses) {
    for (const auto& [id, T] : poses) PoseToArray(T, blocks[index.at(id)].data());
  }
  std::array<const double*, 2> Params(const PoseGraphEdge& e) const {
    return {blocks[index.at(e.from)].data(), blocks[index.at(e.to)].data()};
  }
  /// 2 x the solver's cost at the current blocks; infinity when a residual is not finite.
  double Chi2(const PoseGraph& graph) const {
    double chi2 = 0.0;
    for (size_t k = 0; k < graph.edges.size(); ++k) {
      const std::array<const double*, 2> p = Params(graph.edges[k]);
      Vector6d r;
      if (!factors[k]->Evaluate(p.data(), r.data(), nullptr) || !r.allFinite())
        return std::numeric_limits<double>::infinity();
      double rho[3] = {r.squaredNorm(), 1.0, 0.0};
      if (losses[k]) losses[k]->Evaluate(rho[0], rho);
      chi2 += rho[0];
    }
    return chi2;
  }
  /// Whether edge k takes part in the solve (GNC drops the edges it weighs 0).
  bool Active(size_t k) const { return weights.empty() || weights[k].weight > 0.0; }
  /// Each edge's whitened residual (stated information, no loss) at the current blocks.
  void Residuals(const PoseGraph& graph, std::vector<gnc::Residual>& r) const {
    r.resize(graph.edges.size());
    for (size_t k = 0; k < graph.edges.size(); ++k) {
      const std::array<const double*, 2> p = Params(graph.edges[k]);
      factors[k]->Evaluate(p.data(), r[k].data(), nullptr);
    }
  }
};

void BuildProblem(const PoseGraph& graph, const PoseGraphSolveOptions& options, Problem& pb,
                  PoseGraphResult& result) {
  pb.blocks.reserve(graph.vertices.size());
  for (const auto& [id, T] : graph.vertices) {
    pb.index[id] = static_cast<int>(pb.blocks.size());
    pb.blocks.emplace_back();
    PoseToArray(T, pb.blocks.back().data());
  }
  if (options.loop_cauchy_scale > 0.0)
    pb.cauchy = std::make_unique<ceres::CauchyLoss>(options.loop_cauchy_scale);
  pb.factors.reserve(graph.edges.size());
  for (const PoseGraphEdge& e : graph.edges) {
    const Matrix6d L = SqrtInformationFromInformation<6>(e.information, EdgeName(e));
    pb.factors.push_back(std::make_unique<G2oSe3Factor>(e.T_from_to, L));
    pb.losses.push_back(IsLoop(e) && !options.loop_gnc ? pb.cauchy.get() : nullptr);
    const std::array<const double*, 2> params = pb.Params(e);
    Vector6d r;
    if (!pb.factors.back()->Evaluate(params.data(), r.data(), nullptr) || !r.allFinite()) {
      throw NumericError(EdgeName(e) + ": residual is not finite at the initial poses");
    }
  }
  // Blocks that carry an edge; FIX vertices, or else the first vertex, are held constant.
  pb.used.assign(pb.blocks.size(), 0);
  for (const PoseGraphEdge& e : graph.edges)
    pb.used[pb.index.at(e.from)] = pb.used[pb.index.at(e.to)] = 1;
  pb.constant.assign(pb.blocks.size(), 0);
  for (const int id : graph.fixed) pb.constant[pb.index.at(id)] = 1;
  result.num_fixed = static_cast<int>(graph.fixed.size());
  if (graph.fixed.empty() && !graph.vertices.empty()) {
    pb.constant[0] = 1;
    result.num_fixed = 1;
    result.notes.push_back("no FIX vertex: gauge fixed at vertex " +
                           std::to_string(graph.vertices.begin()->first));
  }
}

/// Sets the blocks to the start the options ask for (kAuto: the lower cost of the two).
void ChooseStart(const PoseGraph& graph, const PoseGraphSolveOptions& options, Problem& pb,
                 PoseGraphResult& result) {
  const auto t0 = Clock::now();
  result.given_chi2 = pb.Chi2(graph);
  // kAuto: a given start whose chi^2 is within kPoorStart times its expectation (6 per edge) is
  // consistent with the noise, and Gauss-Newton converges from it in a few steps: kept without
  // computing the chordal one.
  constexpr double kPoorStart = 10.0;
  const bool poor = result.given_chi2 > kPoorStart * 6.0 * static_cast<double>(graph.edges.size());
  if (options.start == PoseGraphStart::kChordal ||
      (options.start == PoseGraphStart::kAuto && poor)) {
    std::set<int> held;
    for (const auto& [id, k] : pb.index) {
      if (pb.constant[k]) held.insert(id);
    }
    pb.SetPoses(ChordalInitialization(graph, held));
    result.chordal_chi2 = pb.Chi2(graph);
    if (options.start == PoseGraphStart::kChordal || result.chordal_chi2 < result.given_chi2) {
      result.start = "chordal";
    } else {
      pb.SetPoses(graph.vertices);
    }
    char note[160];
    std::snprintf(note, sizeof(note), "start: %s (chi2 %.6g given, %.6g chordal)",
                  result.start.c_str(), result.given_chi2, result.chordal_chi2);
    result.notes.emplace_back(note);
  }
  result.start_time_s = std::chrono::duration<double>(Clock::now() - t0).count();
}

void SolveWithCeres(const PoseGraph& graph, const SolverSettings& settings, Problem& pb,
                    PoseGraphResult& result) {
  PoseManifold manifold;
  ceres::Problem::Options problem_options;
  problem_options.manifold_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  problem_options.cost_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  problem_options.loss_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  ceres::Problem problem(problem_options);
  for (size_t k = 0; k < graph.edges.size(); ++k) {
    if (!pb.Active(k)) continue;
    const PoseGraphEdge& e = graph.edges[k];
    problem.AddResidualBlock(pb.factors[k].get(), const_cast<ceres::LossFunction*>(pb.losses[k]),
                             pb.blocks[pb.index.at(e.from)].data(),
                             pb.blocks[pb.index.at(e.to)].data());
  }
  for (size_t b = 0; b < pb.blocks.size(); ++b) {
    if (!pb.used[b] || !problem.HasParameterBlock(pb.blocks[b].data())) continue;
    problem.SetManifold(pb.blocks[b].data(), &manifold);
    if (pb.constant[b]) problem.SetParameterBlockConstant(pb.blocks[b].data());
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
}

void SolveWithSparseLm(const PoseGraph& graph, const SolverSettings& settings, Problem& pb,
                       PoseGraphResult& result) {
  PoseManifold manifold;
  SparseLm lm;
  // Blocks without an active edge (all theirs dropped by GNC) are held where they are.
  std::vector<char> active(pb.blocks.size(), 0);
  for (size_t k = 0; k < graph.edges.size(); ++k) {
    if (!pb.Active(k)) continue;
    active[pb.index.at(graph.edges[k].from)] = active[pb.index.at(graph.edges[k].to)] = 1;
  }
  for (size_t b = 0; b < pb.blocks.size(); ++b) {
    lm.AddParameterBlock(pb.blocks[b].data(), 7, &manifold);
    if (pb.constant[b] || !active[b]) lm.SetParameterBlockConstant(static_cast<int>(b));
  }
  std::vector<size_t> edge_of;  // the edge of each residual block
  for (size_t k = 0; k < graph.edges.size(); ++k) {
    if (!pb.Active(k)) continue;
    const PoseGraphEdge& e = graph.edges[k];
    lm.AddResidualBlock(pb.factors[k].get(), pb.losses[k],
                        {pb.index.at(e.from), pb.index.at(e.to)});
    edge_of.push_back(k);
  }
  // Pose graphs converge linearly in their tail, where H changes little from one iteration to
  // the next: the step comes from a few conjugate-gradient iterations preconditioned with an
  // earlier factorization, and H is factored anew only when those do not reach 1e-2.
  SparseLmOptions options = MakeSparseLmOptions(settings);
  options.reuse_factorization = true;
  options.pcg_tolerance = 1e-2;
  // Undamped steps until one is rejected, and the last decrease kept (pose_graph_bench).
  options.gauss_newton_min_quality = 0.0;
  options.keep_last_decrease = true;
  const SparseLmSummary summary = lm.Solve(options);
  if (summary.failed_residual >= 0) {
    throw NumericError(
        EdgeName(graph.edges[edge_of[static_cast<size_t>(summary.failed_residual)]]) +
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
  result.gauss_newton_steps = summary.gauss_newton_steps;
}

void SolveOnce(const PoseGraph& graph, const SolverSettings& settings, Problem& pb,
               PoseGraphResult& result) {
  if (settings.solver == "ceres") {
    SolveWithCeres(graph, settings, pb, result);
  } else {
    SolveWithSparseLm(graph, settings, pb, result);
  }
}

/// GNC-TLS over the loop edges (pose_graph_gnc.h): the rounds' solves stop after a few
/// iterations (the weights change after each), the last runs to convergence.
void SolveWithGnc(const PoseGraph& graph, const PoseGraphSolveOptions& options, Problem& pb,
                  PoseGraphResult& result) {
  constexpr int kRoundIterations = 10;
  pb.weights.resize(graph.edges.size());
  for (size_t k = 0; k < graph.edges.size(); ++k) {
    if (IsLoop(graph.edges[k])) pb.losses[k] = &pb.weights[k];
  }
  gnc::Problem gp;
  for (const PoseGraphEdge& e : graph.edges) gp.gated.push_back(IsLoop(e) ? 1 : 0);
  gp.residuals = [&](std::vector<gnc::Residual>& r) { pb.Residuals(graph, r); };
  bool first = true;
  PoseGraphResult total = result;
  gp.solve = [&](const std::vector<double>& w, bool final_round) {
    for (size_t k = 0; k < w.size(); ++k) pb.weights[k].weight = w[k];
    SolverSettings settings = options.solver;
    if (!final_round) settings.max_iterations = std::min(settings.max_iterations, kRoundIterations);
    // The last solve starts where the rounds left off, already near the minimum: a relative
    // decrease of 1e-5 there stops it short on flat graphs.
    if (final_round) settings.function_tolerance = std::min(settings.function_tolerance, 1e-10);
    PoseGraphResult r = result;
    SolveOnce(graph, settings, pb, r);
    if (first) total.initial_chi2 = r.initial_chi2;
    first = false;
    total.final_chi2 = r.final_chi2;
    total.iterations += r.iterations;
    total.linear_solver_time_s += r.linear_solver_time_s;
    total.evaluation_time_s += r.evaluation_time_s;
    total.factorizations += r.factorizations;
    total.cg_iterations += r.cg_iterations;
    total.gauss_newton_steps += r.gauss_newton_steps;
    total.converged = r.converged;
    total.termination = r.termination;
    return r.iterations;
  };
  gnc::Options go;
  go.gate_chi2 = options.gnc_gate_chi2;
  using S = PoseGraphSolveOptions::GncScale;
  go.scale = options.gnc_scale == S::kStated     ? gnc::Options::Scale::kStated
             : options.gnc_scale == S::kOdometry ? gnc::Options::Scale::kUngated
                                                 : gnc::Options::Scale::kGated;
  // The trusted-start bound: the one ChooseStart's kAuto uses, 10 times the expectation (6).
  go.trusted_start_median_chi2 = 10.0 * 6.0;
  std::vector<double> weights;
  const gnc::Result g = gnc::Run(gp, go, weights);
  result = total;
  result.converged = result.converged && g.converged;
  result.gnc_rounds = g.rounds;
  result.gnc_rejected = g.rejected;
  result.gnc_noise_scale = g.noise_scale;
  char note[160];
  std::snprintf(note, sizeof(note), "GNC: %d rounds, %d of the loop edges dropped, chi2 scale %.3g",
                g.rounds, g.rejected, g.noise_scale);
  result.notes.emplace_back(note);
}

}  // namespace

SolverSettings PoseGraphSolverSettings() {
  SolverSettings s;
  s.function_tolerance = 1e-5;
  return s;
}

PoseGraphResult SolvePoseGraph(PoseGraph& graph, const SolverSettings& settings) {
  PoseGraphSolveOptions options;
  options.solver = settings;
  return SolvePoseGraph(graph, options);
}

PoseGraphResult SolvePoseGraph(PoseGraph& graph, const PoseGraphSolveOptions& options) {
  options.solver.Validate("posegraph");
  if (options.loop_cauchy_scale < 0.0 || !std::isfinite(options.loop_cauchy_scale))
    throw ConfigError("posegraph.loop_cauchy_scale", "must be finite and >= 0");
  if (!(options.gnc_gate_chi2 > 0.0) || !std::isfinite(options.gnc_gate_chi2))
    throw ConfigError("posegraph.gnc_gate_chi2", "must be finite and > 0");
  const auto t0 = Clock::now();
  PoseGraphResult result;
  result.num_vertices = static_cast<int>(graph.vertices.size());
  result.num_edges = static_cast<int>(graph.edges.size());
  Problem pb;
  BuildProblem(graph, options, pb, result);
  if (graph.edges.empty()) {
    result.converged = true;
    result.termination = "no edges";
  } else {
    // GNC starts at the given poses unless asked otherwise: the chordal start is a least-squares
    // relaxation over every loop, the outliers' pull included.
    PoseGraphSolveOptions start_options = options;
    if (options.loop_gnc && options.start == PoseGraphStart::kAuto)
      start_options.start = PoseGraphStart::kGiven;
    ChooseStart(graph, start_options, pb, result);
    if (options.loop_gnc) {
      SolveWithGnc(graph, options, pb, result);
    } else {
      SolveOnce(graph, options.solver, pb, result);
    }
  }
  for (const auto& [id, k] : pb.index) graph.vertices[id] = PoseFromArray(pb.blocks[k].data());
  result.wall_time_s = std::chrono::duration<double>(Clock::now() - t0).count();
  return result;
}

}  // namespace fusemap
