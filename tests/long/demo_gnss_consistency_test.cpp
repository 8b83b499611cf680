// The realistic demo's drive (`fusemap demo`: realistic preset, 32 beams at 1 degree, seed 1),
// mapped with every factor: the GNSS noise split estimated per run must come out near the
// simulator's multipath (correlated over 20 s) and leave the fixes and their error state
// consistent. The split is read off the fix residuals once the lidar, loop, IMU and wheel scales
// have moved the path; read before them (the earlier order), it took the first solve's 2 m height
// error for the fixes' slow error: tau 46 s (the longest lag resolved), chi^2 / redundancy of the
// fixes 2.09 (1.67 within the gate) and of the error state 1.36 (1.34). Now: tau 20.9 s, 1.23
// (1.10) and 1.02 (1.03). Bands: tau within 35 % of 20 s (184 s of fixes, about 9 correlation
// times); the gated figures within [0.8, 1.25], below the earlier 1.67 and 1.34.
#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>
#include <string>

#include "../support/temp_dir.h"
#include "fusemap/pipeline/config.h"
#include "fusemap/pipeline/run.h"
#include "fusemap/sim/kitti_writer.h"
#include "fusemap/sim/sim_config.h"
#include "fusemap/sim/simulate.h"
#include "pipeline/pipeline_test_util.h"

namespace fusemap::pipeline {
namespace {

TEST(DemoGnss, SplitNearTheSimulatorsAndFixesConsistent) {
  const std::filesystem::path dir = test::TempDir("fusemap_demo_gnss_test", "run");
  sim::SimConfig sc = sim::RealisticSimConfig();
  sc.lidar.beams = 32;
  sc.lidar.azimuth_res_deg = 1.0;
  const std::string drive =
      sim::WriteKittiRaw(sim::SimulateDrive(sc), (dir / "drive").string()).drive_dir;
  const RunResult r = RunPipeline(PipelineConfig{}, drive, (dir / "out").string(), {}, {});
  const nlohmann::json j = test::ReadJson(dir / "out" / "report.json").at("consistency");
  const nlohmann::json& gn = j.at("gnss_noise");
  ASSERT_TRUE(gn.at("applied").get<bool>());
  const double tau = gn.at("used").at("correlation_time_s").get<double>();
  const double fixes =
      j.at("by_type").at("gnss").at("gated").at("chi2_per_redundancy").get<double>();
  const double error =
      j.at("by_type").at("gnss_error").at("gated").at("chi2_per_redundancy").get<double>();
  std::printf("tau %.1f s; chi2/redundancy within the gate: fixes %.3f, error state %.3f\n", tau,
              fixes, error);
  EXPECT_NEAR(tau / sc.gnss.multipath_tau_s, 1.0, 0.35);
  EXPECT_GT(fixes, 0.8);
  EXPECT_LT(fixes, 1.25);
  EXPECT_GT(error, 0.8);
  EXPECT_LT(error, 1.25);
  EXPECT_GT(r.gnss_factors, 100);
}

}  // namespace
}  // namespace fusemap::pipeline
