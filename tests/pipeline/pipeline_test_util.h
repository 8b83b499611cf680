// Fixtures the pipeline's run tests share: a fresh scratch folder, a short simulated loop drive
// written once in KITTI raw layout, report.json read back, and the ablation's check that each
// added sensor makes the key frames no worse.
#pragma once

#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "../support/temp_dir.h"
#include "fusemap/pipeline/run.h"
#include "fusemap/sim/kitti_writer.h"
#include "fusemap/sim/simulate.h"
#include "sim_test_util.h"

namespace fusemap::test {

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

/// The ablation row `slug` of `r` (std::runtime_error when the run has none).
inline const pipeline::AblationRow& AblationRowOf(const pipeline::RunResult& r,
                                                  const std::string& slug) {
  for (const pipeline::AblationRow& a : r.ablation) {
    if (a.slug == slug) return a;
  }
  throw std::runtime_error("no ablation row " + slug);
}

/// The sensors added along the ablation's chain: (the row with it, the row without it).
inline std::vector<std::pair<const char*, const char*>> AddedSensors() {
  return {{"loops", "lidar"},
          {"imu", "loops"},
          {"imu_encoder", "imu"},
          {"gnss", "loops"},
          {"all", "imu_encoder"}};
}

/// Each added sensor no worse than the variant without it: the key frames' APE (SE(3)-aligned,
/// against ground truth) with < without x (1 + tol); every pair printed.
inline void ExpectEachAddedSensorNoWorse(const pipeline::RunResult& r, double tol) {
  for (const auto& [with, without] : AddedSensors()) {
    const double a = AblationRowOf(r, with).keyframes_error.ape_rmse_se3;
    const double b = AblationRowOf(r, without).keyframes_error.ape_rmse_se3;
    std::printf("%s vs %s: %.4f / %.4f m\n", with, without, a, b);
    EXPECT_LT(a, b * (1.0 + tol)) << with << " vs " << without;
  }
}

}  // namespace fusemap::test
