// The KITTI odometry 00 route simulated with bench/kitti00/sim.yaml and mapped with the three
// configurations of bench/kitti00/ (as bench/kitti00/run.sh does): the APE targets of the
// optimized key frames against the simulator's ground truth, and the ablation of all.yaml (each
// added sensor no worse than the variant without it). One test case, so that the 3.7 km
// drive is simulated once; it is written to a folder unique to the process and removed after.
#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <string>

#include "fusemap/pipeline/config.h"
#include "fusemap/pipeline/run.h"
#include "fusemap/sim/kitti_writer.h"
#include "fusemap/sim/sim_config.h"
#include "fusemap/sim/simulate.h"
#include "pipeline/pipeline_test_util.h"
#include "test_support.h"

namespace fusemap::pipeline {
namespace {

namespace fs = std::filesystem;

struct ScratchDir {
  fs::path path =
      fs::temp_directory_path() / ("fusemap_kitti00_route_test_" + std::to_string(::getpid()));
  ScratchDir() {
    fs::remove_all(path);
    fs::create_directories(path);
  }
  ~ScratchDir() {
    std::error_code ec;
    fs::remove_all(path, ec);
  }
};

TEST(Kitti00Route, AccuracyTargets) {
  FUSEMAP_REQUIRE_DATA("kitti/odometry/poses/00.txt");
  FUSEMAP_REQUIRE_DATA("kitti/odometry/sequences/00/times.txt");
  const fs::path bench = fs::path(FUSEMAP_SOURCE_DIR) / "bench" / "kitti00";
  const ScratchDir scratch;

  sim::SimConfig sc = sim::LoadSimConfig((bench / "sim.yaml").string());
  sc.trajectory.from_file.file = (test::DataDir() / "kitti/odometry/poses/00.txt").string();
  sc.trajectory.from_file.format = "kitti-poses";
  std::string drive;
  {
    const sim::SimResult sim_result = sim::SimulateDrive(sc);
    drive = sim::WriteKittiRaw(sim_result, (scratch.path / "drive").string()).drive_dir;
  }

  auto run = [&](const std::string& name, bool ablation) {
    const PipelineConfig c = LoadPipelineConfig((bench / (name + ".yaml")).string());
    RunOptions o;
    o.ablation = ablation;
    const RunResult r = RunPipeline(c, drive, (scratch.path / name).string(), {}, o);
    EXPECT_GT(r.keyframes, 1000) << name;
    EXPECT_GT(r.loops, 20) << name;
    EXPECT_TRUE(r.keyframes_error.available) << name;
    std::printf("%s: key frames %d, loops %d, APE %.3f m (SE3-aligned), RPE %.3f m, %.1f s\n",
                name.c_str(), r.keyframes, r.loops, r.keyframes_error.ape_rmse_se3,
                r.keyframes_error.rpe_rmse, r.time_s);
    return r;
  };
  const RunResult imu = run("lidar_imu_loops", false);
  const RunResult all = run("all", true);  // and the ablation on its front end
  const RunResult lidar = run("lidar_loops", false);
  for (const auto& [type, t] : all.consistency.by_type) {
    std::printf(
        "all: %-10s chi2/redundancy %.3f, within the gate %.3f (%d of %d outside), "
        "covariance scale %.3g\n",
        type.c_str(), t.robust_chi2_per_redundancy(), t.gated_chi2_per_redundancy(), t.outside_gate,
        t.factors, t.covariance_scale);
  }
  // A consistent noise model: chi^2 / redundancy of every factor type of "all" after its final
  // solve within 0.8-1.25 (measured lidar 1.12, IMU 1.10, wheel 1.06, GNSS 1.00). The loops are
  // left out: their Cauchy loss weighs their tail down (0.37 robust, 1.05 within the gate).
  for (const char* type : {"lidar", "imu", "wheel", "gnss"}) {
    const double x = all.consistency.by_type.at(type).robust_chi2_per_redundancy();
    EXPECT_GT(x, 0.8) << type;
    EXPECT_LT(x, 1.25) << type;
  }
  EXPECT_GT(imu.imu_factors, 1000);
  EXPECT_GT(all.gnss_factors, 300);
  EXPECT_EQ(lidar.imu_factors, 0);

  EXPECT_LE(imu.keyframes_error.ape_rmse_se3, 1.0);  // lidar + IMU + loops, no GNSS
  EXPECT_LE(all.keyframes_error.ape_rmse_se3, 0.3);  // with GNSS (1 Hz, 1 m / 2 m)
  // The IMU must not make it worse than lidar and loops alone.
  EXPECT_LE(imu.keyframes_error.ape_rmse_se3, lidar.keyframes_error.ape_rmse_se3);

  // The ablation: each sensor added along the chain no worse than the variant without it, with
  // < without x (1 + 10 %), and lidar + loops + IMU the best row without GNSS or within 10 % of
  // it. Measured 0.0710 / 0.0164 / 0.0115 / 0.0106 / 0.0168 / 0.0105 m (lidar / + loops / + IMU
  // / + IMU + encoder / + GNSS / all; the route's heading along its path, the gyro's deskew with
  // its bias estimated): GNSS after loops 2.4 % worse, + IMU 8.5 % above + IMU + encoder.
  constexpr double kTol = 0.10;
  double best_without_gnss = 1e9;
  for (const AblationRow& a : all.ablation) {
    ASSERT_TRUE(a.keyframes_error.available) << a.name;
    std::printf("%-16s APE %.4f m\n", a.name.c_str(), a.keyframes_error.ape_rmse_se3);
    if (!a.used.gnss)
      best_without_gnss = std::min(best_without_gnss, a.keyframes_error.ape_rmse_se3);
  }
  test::ExpectEachAddedSensorNoWorse(all, kTol);
  EXPECT_LT(test::AblationRowOf(all, "imu").keyframes_error.ape_rmse_se3,
            best_without_gnss * (1.0 + kTol));
}

}  // namespace
}  // namespace fusemap::pipeline
