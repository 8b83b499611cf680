// The standard 3-D pose-graph benchmarks solved by fusemap (g2o's EDGE_SE3:QUAT error with
// analytic Jacobians, PoseGraphSolverSettings) and, in the same run, by a plain Ceres pose-graph
// program: an AutoDiffCostFunction of the same error with Ceres' defaults as its pose-graph example
// sets them (SPARSE_NORMAL_CHOLESKY, up to 200 iterations, one thread). Prints the median wall time
// of `repeats` solves (file read excluded, problem construction included), its process CPU time
// (all threads; the steadier figure on a shared machine), iterations and final chi^2.
//
//   posegraph_bench [--repeats N] [--threads T] [--ceres-threads T] [--sparse
//   suite_sparse|eigen_sparse]
//                   [--via-ceres] [file.g2o ...]   (default: the three benchmarks)
// --via-ceres adds fusemap's factors solved by ceres::Solve (SolverSettings::solver = "ceres").
// --large-noise [--seed S] solves, instead of each file, its large-noise version
// (large_noise_graph.h: noisy measurements, start chained from the noisy odometry).
// A file that cannot be read is reported and the others still run.
#include <ceres/autodiff_cost_function.h>
#include <ceres/manifold.h>
#include <ceres/problem.h>
#include <ceres/product_manifold.h>
#include <ceres/solver.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <map>
#include <string>
#include <vector>

#include "fusemap/backend/pose_graph.h"
#include "fusemap/backend/pose_graph_solver.h"
#include "fusemap/core/information_projection.h"
#include "fusemap/factors/pose_manifold.h"
#include "fusemap/factors/sqrt_information.h"
#include "fusemap/io/g2o.h"
#include "large_noise_graph.h"

namespace {

using fusemap::Matrix6d;
using fusemap::PoseGraph;

/// g2o's EDGE_SE3:QUAT error, templated for automatic differentiation.
struct G2oErrorFunctor {
  Eigen::Quaterniond q_z;
  Eigen::Vector3d p_z;
  Matrix6d sqrt_info;

  template <typename T>
  bool operator()(const T* xi, const T* xj, T* residuals) const {
    const Eigen::Map<const Eigen::Matrix<T, 3, 1>> p_i(xi), p_j(xj);
    const Eigen::Map<const Eigen::Quaternion<T>> q_i(xi + 3), q_j(xj + 3);
    const Eigen::Quaternion<T> q_z_inv = q_z.conjugate().cast<T>();
    const Eigen::Quaternion<T> q_e = q_z_inv * q_i.conjugate() * q_j;
    const Eigen::Matrix<T, 3, 1> t = q_z_inv * (q_i.conjugate() * (p_j - p_i) - p_z.cast<T>());
    const T sign = q_e.w() < T(0) ? T(-1) : T(1);
    Eigen::Matrix<T, 6, 1> e;
    e << t, sign * q_e.x(), sign * q_e.y(), sign * q_e.z();
    Eigen::Map<Eigen::Matrix<T, 6, 1>>{residuals} = sqrt_info.cast<T>() * e;
    return true;
  }
};

struct Run {
  double time_s = 0.0;
  int iterations = 0;
  double chi2 = 0.0;
  double cpu_s = 0.0;
  double linear_s = 0.0, eval_s = 0.0;
  int factorizations = 0, cg_iterations = 0;
  std::string start;
  double given_chi2 = 0.0, chordal_chi2 = 0.0, start_s = 0.0;
  int gauss_newton_steps = 0;
};

double CpuSeconds() {
  timespec ts{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

Run SolveAutodiff(const PoseGraph& graph, int threads) {
  const double c0 = CpuSeconds();
  const auto t0 = std::chrono::steady_clock::now();
  std::vector<std::array<double, 7>> blocks;
  std::map<int, int> index;
  for (const auto& [id, T] : graph.vertices) {
    index[id] = static_cast<int>(blocks.size());
    blocks.emplace_back();
    fusemap::PoseToArray(T, blocks.back().data());
  }
  ceres::Problem problem;
  for (const fusemap::PoseGraphEdge& e : graph.edges) {
    auto* cost = new ceres::AutoDiffCostFunction<G2oErrorFunctor, 6, 7, 7>(
        new G2oErrorFunctor{e.T_from_to.q, e.T_from_to.p,
                            fusemap::SqrtInformationFromInformation<6>(e.information, "edge")});
    problem.AddResidualBlock(cost, nullptr, blocks[index[e.from]].data(),
                             blocks[index[e.to]].data());
  }
  for (auto& b : blocks) {
    problem.SetManifold(
        b.data(),
        new ceres::ProductManifold<ceres::EuclideanManifold<3>, ceres::EigenQuaternionManifold>());
  }
  if (graph.fixed.empty()) {
    problem.SetParameterBlockConstant(blocks[0].data());
  } else {
    for (const int id : graph.fixed) problem.SetParameterBlockConstant(blocks[index[id]].data());
  }
  ceres::Solver::Options options;
  options.linear_solver_type = ceres::SPARSE_NORMAL_CHOLESKY;
  options.max_num_iterations = 200;
  options.num_threads = threads;
  options.logging_type = ceres::SILENT;
  ceres::Solver::Summary summary;
  ceres::Solve(options, &problem, &summary);
  const double t = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  Run run;
  run.time_s = t;
  run.iterations = static_cast<int>(summary.iterations.size()) - 1;
  run.chi2 = 2.0 * summary.final_cost;
  run.cpu_s = CpuSeconds() - c0;
  return run;
}

Run SolveFusemap(const PoseGraph& graph, int threads, const std::string& solver = "fusemap",
                 const std::string& sparse = "suite_sparse") {
  PoseGraph g = graph;
  fusemap::SolverSettings settings = fusemap::PoseGraphSolverSettings();
  settings.num_threads = threads;
  settings.solver = solver;
  settings.sparse_library = sparse;
  const double c0 = CpuSeconds();
  const auto t0 = std::chrono::steady_clock::now();
  const fusemap::PoseGraphResult r = fusemap::SolvePoseGraph(g, settings);
  const double t = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  Run run;
  run.time_s = t;
  run.iterations = r.iterations;
  run.chi2 = r.final_chi2;
  run.cpu_s = CpuSeconds() - c0;
  run.linear_s = r.linear_solver_time_s;
  run.eval_s = r.evaluation_time_s;
  run.factorizations = r.factorizations;
  run.cg_iterations = r.cg_iterations;
  run.start = r.start;
  run.given_chi2 = r.given_chi2;
  run.chordal_chi2 = r.chordal_chi2;
  run.start_s = r.start_time_s;
  run.gauss_newton_steps = r.gauss_newton_steps;
  return run;
}

double Median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

}  // namespace

namespace {

void RunGraph(const PoseGraph& graph, const std::string& name, int repeats, int threads,
              int ceres_threads, bool via_ceres, const std::string& sparse) {
  if (graph.projected_information > 0) {
    std::printf(
        "%-20s %d information matrices not positive definite: projected (eigenvalues "
        "clamped at %g of the largest; both solvers get the projected ones)\n",
        name.c_str(), graph.projected_information, fusemap::kInformationEigenvalueFloor);
  }
  std::vector<double> tf, ta, cf, ca, tv, cv;
  Run rf{}, ra{}, rv{};
  for (int k = 0; k < repeats; ++k) {  // interleaved, so load changes hit both alike
    if (via_ceres) {
      rv = SolveFusemap(graph, threads, "ceres", sparse);
      tv.push_back(rv.time_s);
      cv.push_back(rv.cpu_s);
    }
    rf = SolveFusemap(graph, threads, "fusemap", sparse);
    tf.push_back(rf.time_s);
    cf.push_back(rf.cpu_s);
    ra = SolveAutodiff(graph, ceres_threads);
    ta.push_back(ra.time_s);
    ca.push_back(ra.cpu_s);
  }
  std::printf(
      "%-20s %8zu %6zu | %7.3fs %7.3fs %4d %14.4f | %7.3fs %7.3fs %4d %14.4f | %.2fx / %.2fx\n",
      name.c_str(), graph.vertices.size(), graph.edges.size(), Median(tf), Median(cf),
      rf.iterations, rf.chi2, Median(ta), Median(ca), ra.iterations, ra.chi2,
      Median(ta) / Median(tf), Median(ca) / Median(cf));
  std::printf(
      "%-20s %15s | of which linear solver %.3fs, evaluation %.3fs; %d factorizations, %d CG "
      "iterations (last run)\n",
      "", "", rf.linear_s, rf.eval_s, rf.factorizations, rf.cg_iterations);
  std::printf(
      "%-20s %15s | start %s (chi2 given %.6g, chordal %.6g; %.3fs), %d Gauss-Newton steps\n", "",
      "", rf.start.c_str(), rf.given_chi2, rf.chordal_chi2, rf.start_s, rf.gauss_newton_steps);
  if (via_ceres) {
    std::printf(
        "%-20s %15s | fusemap factors through ceres::Solve: %7.3fs %7.3fs %4d %14.4f, linear "
        "%.3fs, eval %.3fs\n",
        "", "", Median(tv), Median(cv), rv.iterations, rv.chi2, rv.linear_s, rv.eval_s);
  }
  std::fflush(stdout);
}

}  // namespace

int main(int argc, char** argv) {
  int repeats = 5, threads = 2, ceres_threads = 1;
  bool via_ceres = false, large_noise = false;
  fusemap::bench::LargeNoiseOptions noise;
  std::string sparse = "suite_sparse";
  std::vector<std::string> files;
  for (int a = 1; a < argc; ++a) {
    if (!std::strcmp(argv[a], "--repeats") && a + 1 < argc) {
      repeats = std::max(1, std::atoi(argv[++a]));
    } else if (!std::strcmp(argv[a], "--threads") && a + 1 < argc) {
      threads = std::max(1, std::atoi(argv[++a]));
    } else if (!std::strcmp(argv[a], "--large-noise")) {
      large_noise = true;
    } else if (!std::strcmp(argv[a], "--seed") && a + 1 < argc) {
      noise.seed = static_cast<unsigned>(std::atoi(argv[++a]));
    } else if (!std::strcmp(argv[a], "--via-ceres")) {
      via_ceres = true;
    } else if (!std::strcmp(argv[a], "--sparse") && a + 1 < argc) {
      sparse = argv[++a];
    } else if (!std::strcmp(argv[a], "--ceres-threads") && a + 1 < argc) {
      ceres_threads = std::max(1, std::atoi(argv[++a]));
    } else {
      files.emplace_back(argv[a]);
    }
  }
  if (files.empty()) {
    for (const char* name : {"parking-garage", "sphere2500", "torus3D"}) {
      files.push_back(std::string(FUSEMAP_DATA_DIR) + "/posegraph/" + name + ".g2o");
    }
  }
  std::printf("%-20s %8s %6s | %-40s | %-40s | %s\n", "graph", "vertices", "edges",
              "fusemap analytic: wall  cpu  it  chi2", "ceres autodiff: wall  cpu  it  chi2",
              "speed-up wall / cpu");
  for (const std::string& file : files) {
    std::string name = file.substr(file.find_last_of('/') + 1);
    try {
      PoseGraph graph = fusemap::ReadG2o(file);
      if (large_noise) {
        graph = fusemap::bench::MakeLargeNoiseGraph(graph, noise);
        name = name.substr(0, name.find_last_of('.')) + "-large-noise";
      }
      RunGraph(graph, name, repeats, threads, ceres_threads, via_ceres, sparse);
    } catch (const std::exception& e) {  // bad input is reported, the other files still run
      std::printf("%-20s failed: %s\n", name.c_str(), e.what());
    }
    std::fflush(stdout);
  }
  return 0;
}
