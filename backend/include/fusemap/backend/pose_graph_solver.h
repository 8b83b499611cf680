// Optimizes a g2o pose graph, minimizing g2o's own EDGE_SE3:QUAT chi^2 with fusemap's SparseLm
// (SolverSettings::solver "fusemap", the default) or ceres::Solve ("ceres").
#pragma once

#include <string>
#include <vector>

#include "fusemap/backend/pose_graph.h"
#include "fusemap/backend/solver_options.h"

namespace fusemap {

struct PoseGraphResult {
  int num_vertices = 0;
  int num_edges = 0;
  int num_fixed = 0;
  int iterations = 0;
  double initial_chi2 = 0.0;
  double final_chi2 = 0.0;
  double wall_time_s = 0.0;  ///< problem construction + solve
  double linear_solver_time_s = 0.0;
  double evaluation_time_s = 0.0;  ///< residuals and Jacobians
  int factorizations = 0;          ///< numeric Cholesky factorizations (fusemap's solver)
  int cg_iterations = 0;           ///< preconditioned CG iterations between them
  bool converged = false;
  std::string start = "given";     ///< "given" (the graph's poses) or "chordal"
  double given_chi2 = 0.0;         ///< cost x 2 at the graph's poses (robust loss applied)
  double chordal_chi2 = 0.0;       ///< the same at the chordal start (0 when not computed)
  double start_time_s = 0.0;       ///< chordal initialization and the comparison
  int gauss_newton_steps = 0;      ///< undamped steps of fusemap's solver
  int gnc_rounds = 0;              ///< GNC rounds after the least-squares one (loop_gnc)
  int gnc_rejected = 0;            ///< loop edges GNC dropped (weight 0 at the end)
  double gnc_noise_scale = 1.0;    ///< the chi^2 scale of the last GNC round
  std::string termination;         ///< the solver's message
  std::vector<std::string> notes;  ///< e.g. the automatic gauge fix
};

/// The settings SolvePoseGraph uses by default: 2 threads, and a relative cost-change tolerance of
/// 1e-5. The large-residual benchmarks (torus3D) converge linearly in their tail; stopping at a
/// 1e-5 relative decrease leaves chi^2 within ~0.01% of the fully converged value.
SolverSettings PoseGraphSolverSettings();

/// Where the solve starts. kAuto: when the given poses' chi^2 exceeds 10 times its expectation
/// (60 per edge), the chordal start (ChordalInitialization) is computed and whichever of the two
/// has the lower cost is kept; otherwise the given poses are.
enum class PoseGraphStart { kAuto, kGiven, kChordal };

struct PoseGraphSolveOptions {
  SolverSettings solver = PoseGraphSolverSettings();
  PoseGraphStart start = PoseGraphStart::kAuto;
  /// Cauchy loss on loop edges (those whose vertex ids are not consecutive), scale in units of
  /// the whitened residual; 0: none (g2o's plain chi^2).
  double loop_cauchy_scale = 0.0;
  /// Graduated non-convexity with a truncated-least-squares surrogate over the loop edges
  /// (instead of the Cauchy loss): rounds of weighted solves, each loop's weight set in closed
  /// form between them, until every loop is kept (weight 1) or dropped (weight 0).
  bool loop_gnc = false;
  /// The gate on a loop's chi^2: chi-square with 6 dof at 99 %.
  double gnc_gate_chi2 = 16.81;
  /// The gate's units, re-estimated every round: kLoops, the loop edges' own noise (their median
  /// chi^2 over the chi-square median, 5.348); kOdometry, the same over the odometry edges
  /// (consecutive ids); kStated, the stated information's.
  enum class GncScale { kStated, kOdometry, kLoops } gnc_scale = GncScale::kStated;
};

/// Optimizes `graph` in place (its vertices get the solution). FIX vertices are held constant;
/// when there is none, the vertex with the smallest id is held constant and a note says so.
/// Throws NumericError naming the edge (ids and line) when a residual is not finite.
PoseGraphResult SolvePoseGraph(PoseGraph& graph, const PoseGraphSolveOptions& options);
/// The same with `settings` and the other options at their defaults.
PoseGraphResult SolvePoseGraph(PoseGraph& graph,
                               const SolverSettings& settings = PoseGraphSolverSettings());

}  // namespace fusemap
