// `fusemap sim`: simulate a drive and write it in KITTI raw layout (see sim/README.md).
#include <chrono>
#include <iostream>
#include <nlohmann/json.hpp>

#include "commands.h"
#include "fusemap/core/conventions.h"
#include "fusemap/core/error.h"
#include "fusemap/sim/kitti_writer.h"
#include "fusemap/sim/sim_config.h"
#include "fusemap/sim/simulate.h"

namespace fusemap::app {

int RunSim(const SimOptions& options) {
  using Clock = std::chrono::steady_clock;
  const auto t0 = Clock::now();
  sim::SimConfig config =
      options.config.empty() ? sim::SimConfig{} : sim::LoadSimConfig(options.config);
  if (options.seed >= 0) config.seed = static_cast<uint64_t>(options.seed);
  if (!options.trajectory.empty()) {
    config.trajectory.from_file.file = options.trajectory;
    config.trajectory.from_file.format = options.format;
    config.trajectory.from_file.times = options.times;
    config.trajectory.from_file.calib = options.calib;
  }
  const sim::SimResult result = sim::SimulateDrive(config);
  const auto t1 = Clock::now();
  const sim::WriteSummary sum = sim::WriteKittiRaw(result, options.out_dir);
  const auto t2 = Clock::now();
  const double duration =
      result.truth.empty() ? 0.0 : NsToSec(result.truth.back().t_ns - result.truth.front().t_ns);
  const double t_sim = std::chrono::duration<double>(t1 - t0).count();
  const double t_write = std::chrono::duration<double>(t2 - t1).count();
  if (options.json) {
    nlohmann::json j;
    j["drive_dir"] = sum.drive_dir;
    j["duration_s"] = duration;
    j["path_length_m"] = result.route_length_m;
    j["repeated_streets"] = result.repeated_streets;
    j["oxts_packets"] = sum.oxts_packets;
    j["gnss_fixes"] = sum.gnss_fixes;
    j["scans"] = sum.scans;
    j["points"] = sum.points;
    j["bytes"] = sum.bytes;
    j["world_primitives"] = result.world->primitives().size();
    j["seconds_trajectory_imu_gnss"] = t_sim;
    j["seconds_lidar_and_write"] = t_write;
    std::cout << j.dump(2) << "\n";
  } else {
    std::cout << "fusemap sim: " << sum.drive_dir << "\n"
              << "  drive        " << duration << " s, " << result.route_length_m << " m, "
              << result.repeated_streets << " streets driven twice or more\n"
              << "  oxts         " << sum.oxts_packets << " packets at " << config.imu.rate_hz
              << " Hz\n"
              << "  gnss         " << sum.gnss_fixes << " fixes at " << config.gnss.rate_hz
              << " Hz\n"
              << "  velodyne     " << sum.scans << " sweeps, " << sum.points << " points\n"
              << "  world        " << result.world->primitives().size() << " primitives\n"
              << "  written      " << static_cast<double>(sum.bytes) / 1e6 << " MB in " << t_write
              << " s (trajectory, IMU, GNSS in " << t_sim << " s)\n"
              << "  ground truth " << options.out_dir << "/ground_truth.txt, config "
              << options.out_dir << "/sim.yaml\n";
  }
  return 0;
}

}  // namespace fusemap::app
