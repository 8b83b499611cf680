// gnss.correlation_time_s on a simulated drive whose receiver has multipath errors correlated
// over 20 s: the run that weighs the fixes by their correlation ends closer to the truth in the
// world frame than the run that takes every fix as independent.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <string>

#include "fusemap/pipeline/config.h"
#include "fusemap/pipeline/run.h"
#include "fusemap/sim/kitti_writer.h"
#include "fusemap/sim/simulate.h"
#include "sim_test_util.h"

namespace fusemap::pipeline {
namespace {

namespace fs = std::filesystem;

fs::path TempDir(const std::string& name) {
  const fs::path p = fs::temp_directory_path() /
                     ("fusemap_gnss_correlation_" + std::to_string(::getpid()) + "_" + name);
  fs::remove_all(p);
  fs::create_directories(p);
  return p;
}

// A 300 m drive round two blocks with the realistic preset's lidar, IMU and wheel effects and a
// receiver whose error is mostly multipath (1.5 m, tau 20 s, everywhere: range 1e4 m) on top of
// 0.3 m white noise, no outages.
const std::string& CorrelatedGnssDrive() {
  static const std::string drive = [] {
    sim::SimConfig c = sim::RealisticSimConfig();
    const sim::SimConfig s = sim::test::ShortDrive(4, 300.0);
    c.seed = s.seed;
    c.city = s.city;
    c.lidar.beams = s.lidar.beams;
    c.lidar.azimuth_res_deg = s.lidar.azimuth_res_deg;
    c.gnss.outages.clear();
    c.gnss.sigma_h_m = 0.3;
    c.gnss.sigma_v_m = 0.6;
    c.gnss.multipath_sigma_m = 1.5;
    c.gnss.multipath_tau_s = 20.0;
    c.gnss.multipath_range_m = 1e4;
    return sim::WriteKittiRaw(sim::SimulateDrive(c), TempDir("drive").string()).drive_dir;
  }();
  return drive;
}

RunResult RunWith(double correlation_time_s, const std::string& name) {
  PipelineConfig c;
  c.factors.loop = false;
  c.gnss.correlation_time_s = correlation_time_s;
  return RunPipeline(c, CorrelatedGnssDrive(), TempDir(name).string());
}

TEST(GnssCorrelationRun, CorrelatedFixesWeighedByTheirCorrelationBeatIndependentFixes) {
  const RunResult white = RunWith(0.0, "white");
  const RunResult corr = RunWith(20.0, "corr");
  ASSERT_TRUE(white.keyframes_error.available);
  ASSERT_TRUE(corr.keyframes_error.available);
  EXPECT_EQ(white.gnss_factors, corr.gnss_factors);
  std::printf("unaligned key-frame APE: independent fixes %.3f m, tau 20 s %.3f m\n",
              white.keyframes_error.ape_rmse_none, corr.keyframes_error.ape_rmse_none);
  EXPECT_LT(corr.keyframes_error.ape_rmse_none, white.keyframes_error.ape_rmse_none);
}

}  // namespace
}  // namespace fusemap::pipeline
