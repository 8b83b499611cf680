// `fusemap posegraph IN.g2o [--out OUT.g2o] [--json] [--loop-loss none|cauchy|gnc]`: optimizes a
// g2o pose graph with g2o's own EDGE_SE3:QUAT chi^2 and reports vertices, edges, iterations, chi^2
// before and after, wall time.
#include <cstdio>
#include <iostream>
#include <nlohmann/json.hpp>
#include <string>

#include "commands.h"
#include "fusemap/backend/pose_graph.h"
#include "fusemap/backend/pose_graph_solver.h"
#include "fusemap/core/error.h"
#include "fusemap/core/information_projection.h"
#include "fusemap/io/g2o.h"

namespace fusemap::app {

int RunPoseGraph(const PoseGraphOptions& options) {
  G2oReadOptions read;
  read.strict_information = options.strict;
  PoseGraph graph = ReadG2o(options.input, read);
  // An empty graph or one without edges has nothing to optimize: no chi2, no convergence.
  if (graph.vertices.empty()) {
    throw InputError(options.input, 0,
                     "no vertices (no VERTEX_SE3:QUAT line): nothing to optimize");
  }
  if (graph.edges.empty()) {
    throw InputError(options.input, 0,
                     "no edges (no EDGE_SE3:QUAT line) between its " +
                         std::to_string(graph.vertices.size()) + " vertices: nothing to optimize");
  }
  PoseGraphSolveOptions solve;
  solve.solver.max_iterations = options.max_iterations;
  solve.solver.num_threads = options.threads;
  solve.start = options.start == "given"     ? PoseGraphStart::kGiven
                : options.start == "chordal" ? PoseGraphStart::kChordal
                                             : PoseGraphStart::kAuto;
  solve.loop_cauchy_scale = options.loop_loss == "cauchy" ? 1.0 : 0.0;
  solve.loop_gnc = options.loop_loss == "gnc";
  const PoseGraphResult r = SolvePoseGraph(graph, solve);
  if (!options.output.empty()) WriteG2o(options.output, graph);

  if (options.json) {
    const nlohmann::json j{{"input", options.input},
                           {"output", options.output},
                           {"vertices", r.num_vertices},
                           {"edges", r.num_edges},
                           {"fixed", r.num_fixed},
                           {"projected_information", graph.projected_information},
                           {"projected_information_lines", graph.projected_information_lines},
                           {"information_eigenvalue_floor", kInformationEigenvalueFloor},
                           {"iterations", r.iterations},
                           {"initial_chi2", r.initial_chi2},
                           {"final_chi2", r.final_chi2},
                           {"wall_time_s", r.wall_time_s},
                           {"start_time_s", r.start_time_s},
                           {"gauss_newton_steps", r.gauss_newton_steps},
                           {"converged", r.converged},
                           {"start", r.start},
                           {"start_chi2", {{"given", r.given_chi2}, {"chordal", r.chordal_chi2}}},
                           {"loop_loss", options.loop_loss},
                           {"gnc_rounds", r.gnc_rounds},
                           {"gnc_dropped_loops", r.gnc_rejected},
                           {"termination", r.termination},
                           {"notes", r.notes}};
    std::cout << j.dump(2) << "\n";
    return 0;
  }
  std::printf("graph:        %s\n", options.input.c_str());
  std::printf("vertices:     %d (%d fixed)\n", r.num_vertices, r.num_fixed);
  std::printf("edges:        %d\n", r.num_edges);
  if (graph.projected_information > 0) {
    std::printf(
        "projected:    %d information matrices not positive definite (eigenvalues clamped "
        "at %g of the largest), first at line %d\n",
        graph.projected_information, kInformationEigenvalueFloor,
        graph.projected_information_lines.front());
  }
  std::printf("iterations:   %d (%s)\n", r.iterations, r.converged ? "converged" : "not converged");
  std::printf("initial chi2: %.6f\n", r.initial_chi2);
  std::printf("final chi2:   %.6f\n", r.final_chi2);
  std::printf("wall time:    %.3f s\n", r.wall_time_s);
  for (const std::string& note : r.notes) std::printf("note:         %s\n", note.c_str());
  if (!options.output.empty()) std::printf("written:      %s\n", options.output.c_str());
  return 0;
}

}  // namespace fusemap::app
