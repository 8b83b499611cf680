// The key-frame graph at the slides' scale and beyond, from a perturbed start (0.5 m, 20 mrad,
// 0.3 m/s per state, zero biases):
//  1. 1913 key frames with lidar odometry, GNSS, IMU and loop closures: fusemap (analytic
//     Jacobians, KeyFrameGraph with its own SparseLm), the same graph solved by ceres::Solve
//     (SolverSettings::solver = "ceres"), and the same residuals in Ceres
//     NumericDiffCostFunctions (central differences) with Ceres' solver settings, side by side,
//     medians of the repeats.
//  2. Time per iteration for 500 ... 8000 key frames.
//
//   keyframe_graph_bench [--repeats N] [--threads T]
// Environment knobs for ablations: FUSEMAP_BENCH_LOOP_EVERY (key frames per loop closure),
// FUSEMAP_BENCH_IMU=0, FUSEMAP_BENCH_SPARSE=suite_sparse|eigen_sparse,
// FUSEMAP_BENCH_SKIP_SCALING=1.
//
// "cpu" is the process CPU time of the solve (all threads): on a machine shared with other work it
// is the steadier figure; wall time is what a user waits.
#include <ceres/numeric_diff_cost_function.h>
#include <ceres/problem.h>
#include <ceres/solver.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <memory>
#include <vector>

#include "fusemap/backend/keyframe_graph.h"
#include "fusemap/factors/gnss_factor.h"
#include "fusemap/factors/imu_factor.h"
#include "fusemap/factors/prior_factor.h"
#include "fusemap/factors/relative_pose_factor.h"
#include "fusemap/testing/simulated_drive.h"

namespace {

using namespace fusemap;

double CpuSeconds() {
  timespec ts{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

double Seconds(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

// Functors that evaluate an analytic factor without its Jacobians, for numeric differentiation.
struct Eval1 {
  std::shared_ptr<ceres::CostFunction> f;
  bool operator()(const double* a, double* r) const {
    const double* p[] = {a};
    return f->Evaluate(p, r, nullptr);
  }
};
struct Eval2 {
  std::shared_ptr<ceres::CostFunction> f;
  bool operator()(const double* a, const double* b, double* r) const {
    const double* p[] = {a, b};
    return f->Evaluate(p, r, nullptr);
  }
};
struct Eval4 {
  std::shared_ptr<ceres::CostFunction> f;
  bool operator()(const double* a, const double* b, const double* c, const double* d,
                  double* r) const {
    const double* p[] = {a, b, c, d};
    return f->Evaluate(p, r, nullptr);
  }
};

struct Run {
  double time_s;
  int iterations;
  double cost_before, cost_after;
  int edges;
  double linear_s = 0.0, eval_s = 0.0;
  double cpu_s = 0.0;
};

Run SolveAnalytic(const SimulatedDrive& d, int threads, const char* solver = "fusemap") {
  KeyFrameGraphConfig c;
  c.T_b_l = d.options.T_b_l;
  c.p_b_a = d.options.p_b_a;
  c.solver.num_threads = threads;
  c.solver.solver = solver;
  if (const char* e = std::getenv("FUSEMAP_BENCH_SPARSE")) c.solver.sparse_library = e;
  KeyFrameGraph g(c);
  for (int k = 0; k < d.options.num_keyframes; ++k) AddToGraph(d, k, g);
  const double c0 = CpuSeconds();
  const auto t0 = std::chrono::steady_clock::now();
  const SolveReport r = g.Optimize(SolveKind::kBatch);
  return {Seconds(t0), r.iterations,           r.cost_before,       r.cost_after,
          r.edges,     r.linear_solver_time_s, r.evaluation_time_s, CpuSeconds() - c0};
}

/// The same graph as KeyFrameGraph builds it, with every factor differentiated numerically.
Run SolveNumeric(const SimulatedDrive& d, int threads) {
  const int n = d.options.num_keyframes;
  std::vector<std::array<double, 16>> x(static_cast<size_t>(n));  // pose (7) + speed-bias (9)
  for (int k = 0; k < n; ++k) {
    PoseToArray(SE3(d.initial[k].q, d.initial[k].p), x[k].data());
    SpeedBiasToArray(d.initial[k], x[k].data() + 7);
  }
  PoseManifold manifold;
  ceres::Problem::Options po;
  po.manifold_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  ceres::Problem problem(po);
  using ceres::CENTRAL;
  auto add1 = [&](std::shared_ptr<ceres::CostFunction> f, double* a, int m, int sa) {
    if (m == 6 && sa == 7)
      problem.AddResidualBlock(
          new ceres::NumericDiffCostFunction<Eval1, CENTRAL, 6, 7>(new Eval1{f}), nullptr, a);
    if (m == 9 && sa == 9)
      problem.AddResidualBlock(
          new ceres::NumericDiffCostFunction<Eval1, CENTRAL, 9, 9>(new Eval1{f}), nullptr, a);
    if (m == 3 && sa == 7)
      problem.AddResidualBlock(
          new ceres::NumericDiffCostFunction<Eval1, CENTRAL, 3, 7>(new Eval1{f}), nullptr, a);
  };
  Vector9d sb0;
  SpeedBiasToArray(d.prior, sb0.data());
  add1(std::make_shared<PosePriorFactor>(SE3(d.prior.q, d.prior.p), d.prior_pose_cov), x[0].data(),
       6, 7);
  add1(std::make_shared<SpeedBiasPriorFactor>(sb0, d.prior_speed_bias_cov), x[0].data() + 7, 9, 9);
  for (const auto& l : d.lidar) {
    auto f = std::make_shared<RelativePoseFactor>(
        RelativePoseMeasurement::FromLidar(l.T, l.covariance, d.options.T_b_l));
    problem.AddResidualBlock(
        new ceres::NumericDiffCostFunction<Eval2, CENTRAL, 6, 7, 7>(new Eval2{f}), nullptr,
        x[l.i].data(), x[l.j].data());
  }
  for (const auto& l : d.loops) {
    auto f = std::make_shared<RelativePoseFactor>(RelativePoseMeasurement{l.T, l.covariance});
    problem.AddResidualBlock(
        new ceres::NumericDiffCostFunction<Eval2, CENTRAL, 6, 7, 7>(new Eval2{f}),
        new ceres::CauchyLoss(1.0), x[l.i].data(), x[l.j].data());
  }
  for (const auto& g : d.gnss)
    add1(std::make_shared<GnssPositionFactor>(g.p_n, g.cov, d.options.p_b_a), x[g.k].data(), 3, 7);
  for (size_t k = 0; k < d.imu.size(); ++k) {
    auto f = std::make_shared<ImuFactor>(d.imu[k]);
    problem.AddResidualBlock(
        new ceres::NumericDiffCostFunction<Eval4, CENTRAL, 15, 7, 9, 7, 9>(new Eval4{f}), nullptr,
        x[k].data(), x[k].data() + 7, x[k + 1].data(), x[k + 1].data() + 7);
  }
  for (auto& b : x) problem.SetManifold(b.data(), &manifold);
  SolverSettings s;
  s.num_threads = threads;
  const double c0 = CpuSeconds();
  const auto t0 = std::chrono::steady_clock::now();
  ceres::Solver::Summary summary;
  ceres::Solve(MakeSolverOptions(s), &problem, &summary);
  return {Seconds(t0),
          static_cast<int>(summary.iterations.size()) - 1,
          summary.initial_cost,
          summary.final_cost,
          problem.NumResidualBlocks(),
          summary.linear_solver_time_in_seconds,
          summary.residual_evaluation_time_in_seconds + summary.jacobian_evaluation_time_in_seconds,
          CpuSeconds() - c0};
}

double Median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

}  // namespace

int main(int argc, char** argv) {
  int repeats = 5, threads = 2;
  for (int a = 1; a + 1 < argc; ++a) {
    if (!std::strcmp(argv[a], "--repeats"))
      repeats = std::max(1, std::atoi(argv[++a]));
    else if (!std::strcmp(argv[a], "--threads"))
      threads = std::max(1, std::atoi(argv[++a]));
  }

  SimulatedDriveOptions o;  // 1913 key frames, 0.25 s apart, 100 m circle at 8 m/s
  if (const char* e = std::getenv("FUSEMAP_BENCH_LOOP_EVERY")) o.loop_every = std::atoi(e);
  if (const char* e = std::getenv("FUSEMAP_BENCH_IMU")) o.imu = std::atoi(e) != 0;
  const SimulatedDrive d = SimulateDrive(o);
  std::printf("slides' scale: %d key frames, %zu lidar, %zu GNSS, %zu IMU, %zu loop edges\n",
              o.num_keyframes, d.lidar.size(), d.gnss.size(), d.imu.size(), d.loops.size());
  std::vector<double> ta, tn, ca, cn, tc, cc;
  Run ra{}, rn{}, rc{};
  for (int k = 0; k < repeats; ++k) {
    // A fresh drive per solve: the IMU pre-integrations are re-linearized in place.
    ra = SolveAnalytic(SimulateDrive(o), threads);
    ta.push_back(ra.time_s);
    ca.push_back(ra.cpu_s);
    rc = SolveAnalytic(SimulateDrive(o), threads, "ceres");
    tc.push_back(rc.time_s);
    cc.push_back(rc.cpu_s);
    rn = SolveNumeric(SimulateDrive(o), threads);
    tn.push_back(rn.time_s);
    cn.push_back(rn.cpu_s);
  }
  std::printf("%-26s %6s %8s %8s %5s %12s %10s %8s %8s\n", "", "edges", "wall", "cpu", "iter",
              "cost before", "cost after", "linear", "eval");
  std::printf("%-26s %6d %7.3fs %7.3fs %5d %12.4g %10.6g %7.3fs %7.3fs\n", "fusemap analytic",
              ra.edges, Median(ta), Median(ca), ra.iterations, ra.cost_before, ra.cost_after,
              ra.linear_s, ra.eval_s);
  std::printf("%-26s %6d %7.3fs %7.3fs %5d %12.4g %10.6g %7.3fs %7.3fs\n",
              "same factors, ceres::Solve", rc.edges, Median(tc), Median(cc), rc.iterations,
              rc.cost_before, rc.cost_after, rc.linear_s, rc.eval_s);
  std::printf("%-26s %6d %7.3fs %7.3fs %5d %12.4g %10.6g %7.3fs %7.3fs\n",
              "ceres numeric (central)", rn.edges, Median(tn), Median(cn), rn.iterations,
              rn.cost_before, rn.cost_after, rn.linear_s, rn.eval_s);
  std::printf(
      "numeric / analytic: wall %.2fx, cpu %.2fx; ceres::Solve / fusemap: wall %.2fx, cpu %.2fx   "
      "(medians of %d, %d threads)\n\n",
      Median(tn) / Median(ta), Median(cn) / Median(ca), Median(tc) / Median(ta),
      Median(cc) / Median(ca), repeats, threads);
  std::fflush(stdout);

  std::printf("%-10s %7s %6s %9s %9s %12s %12s\n", "keyframes", "edges", "iter", "wall", "cpu",
              "wall/iter", "cpu/iter");
  if (std::getenv("FUSEMAP_BENCH_SKIP_SCALING")) return 0;
  for (const int n : {500, 1000, 2000, 4000, 8000}) {
    SimulatedDriveOptions on = o;
    on.num_keyframes = n;
    std::vector<double> t, c, per, cper;
    Run r{};
    for (int k = 0; k < std::max(1, repeats / 2); ++k) {
      r = SolveAnalytic(SimulateDrive(on), threads);
      t.push_back(r.time_s);
      c.push_back(r.cpu_s);
      per.push_back(r.time_s / std::max(1, r.iterations));
      cper.push_back(r.cpu_s / std::max(1, r.iterations));
    }
    std::printf("%-10d %7d %6d %8.3fs %8.3fs %10.2fms %10.2fms\n", n, r.edges, r.iterations,
                Median(t), Median(c), 1e3 * Median(per), 1e3 * Median(cper));
    std::fflush(stdout);
  }
  return 0;
}
