// `fusemap demo`: the built-in default, needing nothing downloaded. It simulates a city drive of
// about 1.5 km that drives some streets twice with the realistic sensor preset (fixed seed; a
// 32-beam lidar at 1 degree so that it is quick), maps it with every factor, runs the ablation (the
// back end again on each factor subset), prints the table and writes the report, the map and the
// trajectories.
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <nlohmann/json.hpp>

#include "commands.h"
#include "fusemap/core/conventions.h"
#include "fusemap/core/error.h"
#include "fusemap/pipeline/config.h"
#include "fusemap/pipeline/run.h"
#include "fusemap/sim/kitti_writer.h"
#include "fusemap/sim/sim_config.h"
#include "fusemap/sim/simulate.h"
#include "html_report.h"
#include "run_summary.h"

namespace fusemap::app {

int RunDemo(const DemoOptions& options) {
  namespace fs = std::filesystem;
  using Clock = std::chrono::steady_clock;
  const auto t0 = Clock::now();
  const fs::path out(options.out_dir);
  const fs::path sim_dir = out / "drive";
  const fs::path run_dir = out / "run";

  // The default city (1.5 km over a 3 x 3 block grid, seed 1) with every sensor effect on.
  sim::SimConfig sc = sim::RealisticSimConfig();
  sc.lidar.beams = 32;
  sc.lidar.azimuth_res_deg = 1.0;
  if (!options.json) {
    std::fprintf(stderr,
                 "fusemap demo: simulating a %.0f m city drive (seed %llu, preset %s) ...\n",
                 sc.city.length_m, static_cast<unsigned long long>(sc.seed), sc.preset.c_str());
  }
  const sim::SimResult drive = sim::SimulateDrive(sc);
  std::error_code ec;
  fs::remove_all(sim_dir, ec);
  const sim::WriteSummary written = sim::WriteKittiRaw(drive, sim_dir.string());
  const double t_sim = std::chrono::duration<double>(Clock::now() - t0).count();
  if (!options.json) {
    std::fprintf(stderr, "  %zu sweeps, %.0f m, %d streets driven twice or more, in %.1f s\n",
                 written.scans, drive.route_length_m, drive.repeated_streets, t_sim);
  }

  pipeline::RunOptions ro;
  ro.ablation = true;
  ro.before_commit = [](const std::string& dir) { WriteHtmlReport(dir); };
  pipeline::ProgressCallback cb;
  if (!options.json) cb = PrintProgressBar;
  pipeline::PipelineConfig pc;
  // The simulated lidar fires above its nominal elevations, as KITTI's does: the run estimates
  // the offset from the scans alone (the simulator's figure is not passed on).
  pc.lidar.estimate_elevation_offset = true;
  // The IMU's scale-factor sigmas as a user would put in the datasheet's figure: here the
  // simulator's configured ones, as the IMU densities are the simulator's (the defaults of both)
  // and the encoder's is the one the drive states in oxts/noise.txt.
  pc.noise.imu.acc_scale_sigma = sc.imu.acc_scale_sigma;
  pc.noise.imu.gyro_scale_sigma = sc.imu.gyro_scale_sigma;
  const pipeline::RunResult r =
      pipeline::RunPipeline(pc, written.drive_dir, run_dir.string(), cb, ro);
  const double t_total = std::chrono::duration<double>(Clock::now() - t0).count();
  if (options.json) {
    nlohmann::json j = RunSummaryJson(r);
    j["simulation_s"] = t_sim;
    j["total_s"] = t_total;
    j["drive_dir"] = written.drive_dir;
    j["report_html"] = (run_dir / "report.html").string();
    std::printf("%s\n", j.dump(2).c_str());
    return 0;
  }
  PrintRunSummary(stdout, r);
  PrintAblationTable(stdout, r);
  std::printf(
      "\nsimulation %.1f s, mapping and ablation %.1f s, total %.1f s\n"
      "drive:  %s (KITTI raw layout; `fusemap run` it with your own --config)\n"
      "report: %s\nmap:    %s\n",
      t_sim, r.time_s, t_total, written.drive_dir.c_str(), (run_dir / "report.html").c_str(),
      (run_dir / "map.pcd").c_str());
  return 0;
}

}  // namespace fusemap::app
