// `fusemap posegraph IN.g2o [--out OUT.g2o] [--json]`: optimizes a g2o pose graph with g2o's own
// EDGE_SE3:QUAT chi^2 and reports vertices, edges, iterations, chi^2 before and after, wall time.
#include <cstdio>
#include <iostream>
#include <string>
#include <nlohmann/json.hpp>

#include "commands.h"
#include "fusemap/backend/pose_graph.h"
#include "fusemap/backend/pose_graph_solver.h"
#include "fusemap/core/error.h"

namespace fusemap::app {

int RunPoseGraph(const PoseGraphOptions& options) {
  PoseGraph graph = ReadG2o(options.input);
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
  SolverSettings settings = PoseGraphSolverSettings();
  settings.max_iterations = options.max_iterations;
  settings.num_threads = options.threads;
  const PoseGraphResult r = SolvePoseGraph(graph, settings);
  if (!options.output.empty()) WriteG2o(options.output, graph);

  if (options.json) {
    const nlohmann::json j{{"input", options.input},
                           {"output", options.output},
                           {"vertices", r.num_vertices},
                           {"edges", r.num_edges},
                           {"fixed", r.num_fixed},
                           {"iterations", r.iterations},
                           {"initial_chi2", r.initial_chi2},
                           {"final_chi2", r.final_chi2},
                           {"wall_time_s", r.wall_time_s},
                           {"converged", r.converged},
                           {"termination", r.termination},
                           {"notes", r.notes}};
    std::cout << j.dump(2) << "\n";
    return 0;
  }
  std::printf("graph:        %s\n", options.input.c_str());
  std::printf("vertices:     %d (%d fixed)\n", r.num_vertices, r.num_fixed);
  std::printf("edges:        %d\n", r.num_edges);
  std::printf("iterations:   %d (%s)\n", r.iterations, r.converged ? "converged" : "not converged");
  std::printf("initial chi2: %.6f\n", r.initial_chi2);
  std::printf("final chi2:   %.6f\n", r.final_chi2);
  std::printf("wall time:    %.3f s\n", r.wall_time_s);
  for (const std::string& note : r.notes) std::printf("note:         %s\n", note.c_str());
  if (!options.output.empty()) std::printf("written:      %s\n", options.output.c_str());
  return 0;
}

}  // namespace fusemap::app
