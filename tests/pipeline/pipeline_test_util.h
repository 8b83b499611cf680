// Fixtures the pipeline's run tests share: a fresh scratch folder, a short simulated loop drive
// written once in KITTI raw layout, and report.json read back.
#pragma once

#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>

#include "fusemap/sim/kitti_writer.h"
#include "fusemap/sim/simulate.h"
#include "sim_test_util.h"

namespace fusemap::test {

/// An empty folder `<tmp>/<prefix>_<pid>_<name>` (removed first when it exists).
inline std::filesystem::path TempDir(const std::string& prefix, const std::string& name) {
  const std::filesystem::path p = std::filesystem::temp_directory_path() /
                                  (prefix + "_" + std::to_string(::getpid()) + "_" + name);
  std::filesystem::remove_all(p);
  std::filesystem::create_directories(p);
  return p;
}

/// A drive of about `length_m` round two blocks (seed 3), standing 1 s first, written into `dir`;
/// returns its drive folder.
inline std::string WriteLoopDrive(double length_m, const std::filesystem::path& dir) {
  sim::SimConfig c = sim::test::ShortDrive(3, length_m);
  c.city.stationary_start_s = 1.0;
  return sim::WriteKittiRaw(sim::SimulateDrive(c), dir.string()).drive_dir;
}

inline nlohmann::json ReadJson(const std::filesystem::path& p) {
  std::ifstream in(p);
  return nlohmann::json::parse(in);
}

}  // namespace fusemap::test
