// How many false loop closures the back end survives. A rising share of false loops (1, 5, 10,
// 20 % of the true loops, seeded) is added
//  1. to a simulated drive's key-frame graph (KeyFrameGraph: lidar odometry, IMU and loops, GNSS
//     off so that the loops carry the drift correction), whose loops have the configured robust
//     loss; APE against the simulation's truth;
//  2. to standard pose graphs (SolvePoseGraph: plain least squares, a Cauchy loss on loop edges,
//     or GNC over them); APE against the solution of the clean graph. With --renoise the graph
//     has a known truth instead (large_noise_graph.h): the file's solution is the truth, every
//     edge re-drawn from it at the file's stated information (times --renoise-scale; "stated")
//     or at the noise the file's residuals show at its solution ("data", stating that noise),
//     the start chained from the noisy odometry; APE against that truth, so the clean graph's
//     is the noise's own.
// A false loop joins two places at least 50 key frames / vertex ids apart with a measurement a
// place recognizer could return for a look-alike place: a relative pose within 3 m and 20 deg
// (the truth is far from it). "accepted" counts the false loops whose whitened residual at the
// solution is below the 99 % chi-square bound for 6 dof (16.81), i.e. the solution agrees with
// them.
//
//   outlier_bench [--keyframes N] [--no-keyframe-graph] [--shares 0,1,5,10,20]
//                 [--methods plain,cauchy,gnc] [--gnc-scale stated|loops|odometry]
//                 [--renoise stated|data] [--renoise-scale S] [--seed N] [file.g2o ...]
// (default files: sphere2500 and parking-garage; --methods picks the pose-graph rows)
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <random>
#include <string>
#include <vector>

#include "fusemap/backend/keyframe_graph.h"
#include "fusemap/backend/pose_graph.h"
#include "fusemap/backend/pose_graph_solver.h"
#include "fusemap/core/so3.h"
#include "fusemap/factors/g2o_se3_factor.h"
#include "fusemap/factors/relative_pose_factor.h"
#include "fusemap/io/g2o.h"
#include "fusemap/testing/simulated_drive.h"
#include "large_noise_graph.h"

using namespace fusemap;

namespace {

constexpr double kInlierChi2 = 16.81;                         // chi-square, 6 dof, 99 %
std::vector<double> kShares = {0.0, 0.01, 0.05, 0.10, 0.20};  // --shares 0,10
std::string g_methods = "plain,cauchy,gnc";                   // --methods
bool g_keyframe_graph = true;                                 // --no-keyframe-graph
PoseGraphSolveOptions::GncScale g_gnc_scale = PoseGraphSolveOptions::GncScale::kStated;
bool g_renoise = false;            // --renoise
bench::LargeNoiseOptions g_noise;  // --renoise-scale, --seed

double Seconds(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

/// A look-alike place's measurement: within 3 m and 20 deg of the identity.
SE3 FalseMeasurement(std::mt19937& rng) {
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  Eigen::Vector3d p(u(rng), u(rng), 0.2 * u(rng));
  p *= 3.0 * std::abs(u(rng)) / std::max(p.norm(), 1e-9);
  const double yaw = 20.0 * M_PI / 180.0 * u(rng);
  return {so3::ExpQ(Eigen::Vector3d(0.0, 0.0, yaw)), p};
}

std::vector<std::pair<int, int>> FalsePairs(int n_vertices, int count, std::mt19937& rng) {
  std::uniform_int_distribution<int> pick(0, n_vertices - 1);
  std::vector<std::pair<int, int>> pairs;
  while (static_cast<int>(pairs.size()) < count) {
    int i = pick(rng), j = pick(rng);
    if (i > j) std::swap(i, j);
    if (j - i >= 50) pairs.emplace_back(i, j);
  }
  return pairs;
}

// ---- 1. key-frame graph ----

void KeyFrameGraphRow(const SimulatedDriveOptions& o, double share, RobustLoss loss,
                      const char* loss_name) {
  SimulatedDrive d = SimulateDrive(o);
  KeyFrameGraphConfig c;
  c.T_b_l = d.options.T_b_l;
  c.p_b_a = d.options.p_b_a;
  c.use.gnss = false;
  c.loop_loss = loss;
  KeyFrameGraph g(c);
  for (int k = 0; k < o.num_keyframes; ++k) AddToGraph(d, k, g);
  std::mt19937 rng(100 + static_cast<unsigned>(share * 1000));
  const int n_false = static_cast<int>(std::lround(share * static_cast<double>(d.loops.size())));
  const Matrix6d cov = d.loops.empty() ? Matrix6d::Identity() : d.loops.front().covariance;
  std::vector<std::pair<std::pair<int, int>, SE3>> added;
  for (const auto& ij : FalsePairs(o.num_keyframes, n_false, rng)) {
    const SE3 T = FalseMeasurement(rng);
    g.AddLoopClosure(ij.first, ij.second, {T, cov});
    added.push_back({ij, T});
  }
  const auto t0 = std::chrono::steady_clock::now();
  const SolveReport r = g.Optimize(SolveKind::kBatch);
  const double t = Seconds(t0);
  double sq = 0.0;
  for (int k = 0; k < o.num_keyframes; ++k) sq += (g.Pose(k).p - d.truth[k].p).squaredNorm();
  int accepted = 0;
  for (const auto& [ij, T] : added) {
    const RelativePoseFactor f(RelativePoseMeasurement{T, cov});
    std::array<double, 7> a{}, b{};
    PoseToArray(g.Pose(ij.first), a.data());
    PoseToArray(g.Pose(ij.second), b.data());
    const double* p[2] = {a.data(), b.data()};
    Vector6d res;
    f.Evaluate(p, res.data(), nullptr);
    if (res.squaredNorm() < kInlierChi2) ++accepted;
  }
  std::printf(
      "key-frame graph  %-7s %5.0f %% %4d false / %3zu true loops | APE %8.3f m | "
      "accepted %3d | %2d it %6.3f s\n",
      loss_name, 100.0 * share, n_false, d.loops.size(), std::sqrt(sq / o.num_keyframes), accepted,
      r.iterations, t);
  std::fflush(stdout);
}

// ---- 2. standard pose graphs ----

struct Variant {
  const char* name;
  double cauchy;
  bool gnc;
};

/// A loop edge's chi^2 (g2o's error, stated information) at the poses of `g`.
double EdgeChi2(const PoseGraphEdge& e, const PoseGraph& g) {
  const Vector6d err = G2oSe3Factor(e.T_from_to, Matrix6d::Identity())
                           .Error(g.vertices.at(e.from), g.vertices.at(e.to));
  return err.dot(e.information * err);
}

/// The median and maximum chi^2 of the loop edges (ids not consecutive) among edges [0, n).
std::pair<double, double> LoopChi2(const PoseGraph& g, size_t n) {
  std::vector<double> c;
  for (size_t k = 0; k < n; ++k) {
    if (std::abs(g.edges[k].to - g.edges[k].from) != 1) c.push_back(EdgeChi2(g.edges[k], g));
  }
  if (c.empty()) return {0.0, 0.0};
  std::nth_element(c.begin(), c.begin() + static_cast<std::ptrdiff_t>(c.size() / 2), c.end());
  return {c[c.size() / 2], *std::max_element(c.begin(), c.end())};
}

/// Solves `noisy` (false loops from edge `first_false` on) with one variant and prints its row;
/// the false loops it accepts are listed with their chi^2 at the reference and their length there.
void SolveRow(const std::string& name, const PoseGraph& noisy, size_t first_false,
              const PoseGraph& reference, const Variant& v, double share, int loops) {
  PoseGraph g = noisy;
  PoseGraphSolveOptions so;
  if (v.cauchy == 0.0 && !v.gnc) so.solver.max_iterations = 30;
  so.loop_cauchy_scale = v.cauchy;
  so.loop_gnc = v.gnc;
  so.gnc_scale = g_gnc_scale;
  const auto t0 = std::chrono::steady_clock::now();
  const PoseGraphResult r = SolvePoseGraph(g, so);
  const double t = Seconds(t0);
  double sq = 0.0;
  for (const auto& [id, T] : reference.vertices) sq += (g.vertices.at(id).p - T.p).squaredNorm();
  std::string kept;
  int accepted = 0;
  for (size_t k = first_false; k < g.edges.size(); ++k) {
    const PoseGraphEdge& e = g.edges[k];
    const double c = EdgeChi2(e, g);
    if (c >= kInlierChi2) continue;
    ++accepted;
    if (accepted > 4) continue;
    char buf[160];
    const SE3 T = reference.vertices.at(e.from).Inverse() * reference.vertices.at(e.to);
    std::snprintf(buf, sizeof(buf), " [%d-%d chi2 %.3g, at reference %.3g, %.2f m apart]", e.from,
                  e.to, c, EdgeChi2(e, reference), T.p.norm());
    kept += buf;
  }
  const auto [median, max] = LoopChi2(g, first_false);
  std::printf(
      "%-16s %-7s %5.0f %% %4d false / %4d true loops | APE %8.3f m | accepted %3d | "
      "%3d it %7.3f s, chi2 %.4g, true loops' chi2 median %.3g max %.3g, start %s, GNC %d "
      "rounds, %d dropped, scale %.3g, %s%s\n",
      name.c_str(), v.name, 100.0 * share, static_cast<int>(g.edges.size() - first_false), loops,
      std::sqrt(sq / static_cast<double>(reference.vertices.size())), accepted, r.iterations, t,
      r.final_chi2, median, max, r.start.c_str(), r.gnc_rounds, r.gnc_rejected, r.gnc_noise_scale,
      r.termination.c_str(), kept.c_str());
  std::fflush(stdout);
}

/// The clean graph and the poses APE is measured against: the file and its solution, or with
/// --renoise the re-drawn graph and its truth (the file's solution).
std::pair<PoseGraph, PoseGraph> CleanAndReference(const std::string& file, std::string& name) {
  PoseGraph clean = ReadG2o(file);
  if (!g_renoise) {
    PoseGraph reference = clean;
    SolvePoseGraph(reference);
    return {std::move(clean), std::move(reference)};
  }
  bench::LargeNoiseInfo info;
  PoseGraph noisy = bench::MakeLargeNoiseGraph(std::move(clean), g_noise, &info);
  name =
      name.substr(0, name.find_last_of('.')) + (g_noise.stated_information ? "-stated" : "-data");
  PoseGraph at_truth = noisy;
  at_truth.vertices = info.truth.vertices;
  const auto [median, max] = LoopChi2(info.truth, info.truth.edges.size());
  const auto [n_median, n_max] = LoopChi2(at_truth, at_truth.edges.size());
  if (g_noise.stated_information) {
    std::printf("%s: the stated information x %g, %d draws repeated (|vec q| >= 1)", name.c_str(),
                g_noise.information_scale, info.redrawn);
  } else {
    std::printf("%s: sigmas %.4g rad, %.4g m per axis", name.c_str(), info.rot_sigma,
                info.trans_sigma);
  }
  std::printf(
      ", seed %u; the file's loops at its solution: chi2 median %.3g max %.3g; re-drawn, at the "
      "truth: median %.3g max %.3g, total chi2 %.6g (%zu edges)\n",
      g_noise.seed, median, max, n_median, n_max, PoseGraphChi2(at_truth), noisy.edges.size());
  return {std::move(noisy), std::move(info.truth)};
}

void PoseGraphRows(const std::string& file) {
  std::string name = file.substr(file.find_last_of('/') + 1);
  const auto [clean, reference] = CleanAndReference(file, name);
  std::vector<Matrix6d> loop_info;
  int loops = 0;
  for (const PoseGraphEdge& e : clean.edges) {
    if (std::abs(e.to - e.from) != 1) {
      ++loops;
      loop_info.push_back(e.information);
    }
  }
  const Matrix6d info = loop_info.empty() ? Matrix6d::Identity() : loop_info[loop_info.size() / 2];
  // Plain least squares only for the clean graph and at 10 % (capped at 30 iterations: it
  // does not converge with false loops), Cauchy on every share.
  const Variant variants[] = {{"plain", 0.0, false}, {"cauchy", 1.0, false}, {"gnc", 0.0, true}};
  for (const double share : kShares) {
    PoseGraph noisy = clean;
    std::mt19937 rng(200 + static_cast<unsigned>(share * 1000));
    const int n_false = static_cast<int>(std::lround(share * loops));
    const size_t first_false = noisy.edges.size();
    for (const auto& ij : FalsePairs(static_cast<int>(clean.vertices.size()), n_false, rng)) {
      PoseGraphEdge e;
      e.from = std::next(clean.vertices.begin(), ij.first)->first;
      e.to = std::next(clean.vertices.begin(), ij.second)->first;
      e.T_from_to = FalseMeasurement(rng);
      e.information = info;
      noisy.edges.push_back(e);
    }
    for (const Variant& v : variants) {
      if (!v.gnc && v.cauchy == 0.0 && share != 0.0 && share != 0.10) continue;
      if (!std::strstr(g_methods.c_str(), v.name)) continue;
      SolveRow(name, noisy, first_false, reference, v, share, loops);
    }
  }
}

}  // namespace

int main(int argc, char** argv) {
  SimulatedDriveOptions o;
  o.num_keyframes = 1000;
  o.loop_every = 10;
  std::vector<std::string> files;
  for (int a = 1; a < argc; ++a) {
    if (!std::strcmp(argv[a], "--shares") && a + 1 < argc) {
      kShares.clear();
      for (char* t = std::strtok(argv[++a], ","); t; t = std::strtok(nullptr, ","))
        kShares.push_back(std::atof(t) / 100.0);
    } else if (!std::strcmp(argv[a], "--gnc-scale") && a + 1 < argc) {
      const std::string v = argv[++a];
      g_gnc_scale = v == "loops"      ? PoseGraphSolveOptions::GncScale::kLoops
                    : v == "odometry" ? PoseGraphSolveOptions::GncScale::kOdometry
                                      : PoseGraphSolveOptions::GncScale::kStated;
    } else if (!std::strcmp(argv[a], "--methods") && a + 1 < argc) {
      g_methods = argv[++a];
    } else if (!std::strcmp(argv[a], "--renoise") && a + 1 < argc) {
      g_renoise = true;
      g_noise.stated_information = !std::strcmp(argv[++a], "stated");
      g_noise.sigmas_from_residuals = !g_noise.stated_information;
    } else if (!std::strcmp(argv[a], "--renoise-scale") && a + 1 < argc) {
      g_noise.information_scale = std::atof(argv[++a]);
    } else if (!std::strcmp(argv[a], "--seed") && a + 1 < argc) {
      g_noise.seed = static_cast<unsigned>(std::atoi(argv[++a]));
    } else if (!std::strcmp(argv[a], "--no-keyframe-graph")) {
      g_keyframe_graph = false;
    } else if (!std::strcmp(argv[a], "--keyframes") && a + 1 < argc) {
      o.num_keyframes = std::max(400, std::atoi(argv[++a]));
    } else {
      files.emplace_back(argv[a]);
    }
  }
  if (files.empty()) {
    for (const char* n : {"sphere2500", "parking-garage"})
      files.push_back(std::string(FUSEMAP_DATA_DIR) + "/posegraph/" + n + ".g2o");
  }
  try {
    for (const double share : g_keyframe_graph ? kShares : std::vector<double>{}) {
      KeyFrameGraphRow(o, share, RobustLoss::kNone, "plain");
      KeyFrameGraphRow(o, share, RobustLoss::kCauchy, "cauchy");
      KeyFrameGraphRow(o, share, RobustLoss::kGnc, "gnc");
    }
    for (const std::string& f : files) PoseGraphRows(f);
  } catch (const std::exception& e) {
    std::printf("outlier_bench: %s\n", e.what());
    return 1;
  }
  return 0;
}
