// The Husky bag (IMU + wheel + GNSS, no lidar) with the fixes of the first 60 s only: weighing
// them by the correlation time the bag's own fix residuals show (14.4 s, husky_bench's estimate
// from the every-fix solution) leaves the heading at 60 s less tilted by their shared error, so
// the distance to the later fixes drops.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>

#include "fusemap/pipeline/config.h"
#include "fusemap/pipeline/run.h"
#include "test_support.h"

namespace fusemap::pipeline {
namespace {

namespace fs = std::filesystem;

constexpr const char* kHusky = "rosbag/husky_outdoor_imu_wheel_gps.bag";

double UnusedFixRms(const PipelineConfig& config, const std::string& name) {
  const fs::path out = fs::temp_directory_path() /
                       ("fusemap_husky_gnss_corr_" + std::to_string(::getpid()) + "_" + name);
  fs::remove_all(out);
  PipelineConfig c = config;
  c.gnss.use_until_s = 60.0;
  RunPipeline(c, (test::DataDir() / kHusky).string(), out.string());
  std::ifstream in(out / "report.json");
  const nlohmann::json j = nlohmann::json::parse(in);
  fs::remove_all(out);
  return j["gnss_fix_distance"]["unused_fixes"]["rms_m"].get<double>();
}

PipelineConfig Model(double correlation_time_s, double correlated_fraction) {
  PipelineConfig c;
  c.gnss.correlation_time_s = correlation_time_s;
  c.gnss.correlated_fraction = correlated_fraction;
  return c;
}

// Measured: 10.74 m with independent fixes, 8.04 m with 14.4 s (the coth scaling). Tolerance: at
// least 15 % lower.
TEST(HuskyGnssCorrelation, CorrelationWeightedFixesHoldTheHeadingBetter) {
  FUSEMAP_REQUIRE_DATA(kHusky);
  const double white = UnusedFixRms(Model(0.0, 0.0), "white");
  const double corr = UnusedFixRms(Model(14.4, 0.0), "corr");
  std::printf("Husky, fixes of 0-60 s: rms distance to the later fixes %.2f m -> %.2f m\n", white,
              corr);
  EXPECT_LT(corr, 0.85 * white);
}

// The default, the error state (tau 14.4 s, slow share 0.99): measured 9.98 m against 10.74 m
// with independent fixes (0.93) and 11.08 m for wheel + gyro without the IMU factor. Tolerance:
// at least 3 % below independent fixes, and below wheel + gyro.
TEST(HuskyGnssCorrelation, DefaultErrorStateHoldsTheHeadingBetterThanIndependentFixes) {
  FUSEMAP_REQUIRE_DATA(kHusky);
  const double white = UnusedFixRms(Model(0.0, 0.0), "white_d");
  const double state = UnusedFixRms(PipelineConfig{}, "state");
  PipelineConfig no_imu;
  no_imu.factors.imu = false;
  const double gyro_wheel = UnusedFixRms(no_imu, "gyro_wheel");
  std::printf(
      "Husky, fixes of 0-60 s: independent %.2f m, error state %.2f m, wheel + gyro %.2f m\n",
      white, state, gyro_wheel);
  EXPECT_LT(state, 0.97 * white);
  EXPECT_LT(state, gyro_wheel);
}

}  // namespace
}  // namespace fusemap::pipeline
