#include "run_summary.h"

#include <string>

namespace fusemap::app {
namespace {

nlohmann::json ErrorsJson(const pipeline::TrajectoryErrors& e) {
  if (!e.available) return nullptr;
  return {{"ape_rmse_se3_m", e.ape_rmse_se3},
          {"ape_rmse_unaligned_m", e.ape_rmse_none},
          {"rpe_rmse_m", e.rpe_rmse}};
}

std::string FactorList(const FactorSwitches& u) {
  std::string s = u.lidar ? "lidar" : "";
  auto add = [&](bool on, const char* name) {
    if (!on) return;
    if (!s.empty()) s += " ";
    s += name;
  };
  add(u.loop, "loop");
  add(u.imu, "imu");
  add(u.wheel, "wheel");
  add(u.gnss, "gnss");
  return s;
}

}  // namespace

void PrintProgressBar(const pipeline::Progress& p) {
  // At most ten redraws a second (and always the last), so a log of the bar stays small.
  static double last_drawn_s = -1.0;
  const bool done = p.scans_done == p.scans_total;
  if (!done && p.scans_done > 1 && p.elapsed_s - last_drawn_s < 0.1) return;
  last_drawn_s = p.elapsed_s;
  const double frac =
      p.scans_total ? static_cast<double>(p.scans_done) / static_cast<double>(p.scans_total) : 1.0;
  const double rate = p.elapsed_s > 0 ? static_cast<double>(p.scans_done) / p.elapsed_s : 0.0;
  const double eta = rate > 0 ? static_cast<double>(p.scans_total - p.scans_done) / rate : 0.0;
  constexpr int kWidth = 30;
  const int filled = static_cast<int>(frac * kWidth);
  char bar[kWidth + 1];
  for (int i = 0; i < kWidth; ++i) bar[i] = i < filled ? '#' : '.';
  bar[kWidth] = '\0';
  std::fprintf(stderr, "\r[%s] %zu/%zu scans  %5.1f scans/s  ETA %4.0f s  %d key frames  %d loops ",
               bar, p.scans_done, p.scans_total, rate, eta, p.keyframes, p.loops);
  if (done) std::fprintf(stderr, "\n");
}

void PrintRunSummary(std::FILE* out, const pipeline::RunResult& r) {
  std::fprintf(out,
               "%s: %zu scans (%d skipped), %d key frames, %d loops, %d GNSS, %d IMU and %d wheel "
               "factors, %zu map points, %.1f s (back end %.1f s)\n",
               r.dataset.c_str(), r.scans, r.skipped_scans, r.keyframes, r.loops, r.gnss_factors,
               r.imu_factors, r.wheel_factors, r.map_points, r.time_s, r.backend_time_s);
  if (!r.solves.empty()) {
    std::fprintf(out, "%zu optimizations, last: cost %.4g -> %.4g\n", r.solves.size(),
                 r.solves.back().cost_before, r.solves.back().cost_after);
  }
  auto line = [out](const char* name, const pipeline::TrajectoryErrors& e) {
    if (!e.available) {
      std::fprintf(out, "%-22s no ground truth to evaluate against\n", name);
      return;
    }
    std::fprintf(
        out, "%-22s APE RMSE %.3f m SE(3)-aligned, %.3f m unaligned; RPE RMSE %.3f m (%zu poses)\n",
        name, e.ape_rmse_se3, e.ape_rmse_none, e.rpe_rmse, e.poses);
  };
  line("optimized key frames:", r.keyframes_error);
  line("lidar odometry:", r.odometry_error);
  for (const std::string& n : r.notes) std::fprintf(out, "note: %s\n", n.c_str());
}

void PrintAblationTable(std::FILE* out, const pipeline::RunResult& r) {
  if (r.ablation.empty()) return;
  std::fprintf(out, "\n%-16s %-28s %6s %14s %11s %9s\n", "variant", "factors", "loops",
               "APE RMSE [m]", "RPE [m]", "time [s]");
  for (const pipeline::AblationRow& a : r.ablation) {
    const std::string factors = FactorList(a.used);
    if (a.keyframes_error.available) {
      std::fprintf(out, "%-16s %-28s %6d %14.3f %11.3f %9.2f\n", a.name.c_str(), factors.c_str(),
                   a.loops, a.keyframes_error.ape_rmse_se3, a.keyframes_error.rpe_rmse, a.time_s);
    } else {
      std::fprintf(out, "%-16s %-28s %6d %14s %11s %9.2f\n", a.name.c_str(), factors.c_str(),
                   a.loops, "-", "-", a.time_s);
    }
  }
  std::fprintf(out, "(APE: optimized key frames vs ground truth, SE(3)-aligned; RPE: consecutive "
                    "key frames)\n");
}

nlohmann::json RunSummaryJson(const pipeline::RunResult& r) {
  nlohmann::json j = {{"out_dir", r.out_dir},
                      {"run_id", r.run_id},
                      {"scans", r.scans},
                      {"skipped_scans", r.skipped_scans},
                      {"skipped_scans_by_reason", r.skipped_scans_by_reason},
                      {"keyframes", r.keyframes},
                      {"loops", r.loops},
                      {"time_s", r.time_s},
                      {"keyframes_error", ErrorsJson(r.keyframes_error)},
                      {"odometry_error", ErrorsJson(r.odometry_error)}};
  if (!r.ablation.empty()) {
    nlohmann::json rows = nlohmann::json::array();
    for (const pipeline::AblationRow& a : r.ablation) {
      rows.push_back({{"name", a.name},
                      {"factors", FactorList(a.used)},
                      {"loops", a.loops},
                      {"time_s", a.time_s},
                      {"keyframes_error", ErrorsJson(a.keyframes_error)}});
    }
    j["ablation"] = rows;
  }
  return j;
}

}  // namespace fusemap::app
