// The noise-model figures of a pipeline run (chi^2 per factor type in report.json) and the
// lidar covariance calibration (noise.calibrate_lidar) on a short simulated drive: its ablation
// with the calibrated scales, each added sensor compared with the variant without it.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>

#include "../support/temp_dir.h"
#include "fusemap/pipeline/config.h"
#include "fusemap/pipeline/run.h"
#include "fusemap/sim/kitti_writer.h"
#include "fusemap/sim/simulate.h"
#include "pipeline_test_util.h"
#include "sim_test_util.h"

namespace fusemap::pipeline {
namespace {

namespace fs = std::filesystem;

fs::path TempDir(const std::string& name) {
  const fs::path p = fs::temp_directory_path() /
                     ("fusemap_consistency_test_" + std::to_string(::getpid()) + "_" + name);
  fs::remove_all(p);
  fs::create_directories(p);
  return test::RemovedAtExit(p);
}

// ~450 m round two 60 m blocks (streets driven again: loops), the coarse test lidar.
sim::SimConfig LoopDriveConfig() {
  sim::SimConfig c = sim::test::ShortDrive(5, 450.0);
  c.city.stationary_start_s = 1.0;
  return c;
}

const std::string& LoopDrive() {
  static const std::string drive = [] {
    return sim::WriteKittiRaw(sim::SimulateDrive(LoopDriveConfig()), TempDir("drive").string())
        .drive_dir;
  }();
  return drive;
}

// The drive mapped with the default configuration and its ablation, once for the tests below.
const RunResult& DefaultAblation() {
  static const RunResult r = [] {
    RunOptions o;
    o.ablation = true;
    return RunPipeline(PipelineConfig{}, LoopDrive(), TempDir("default_ablation").string(), {}, o);
  }();
  return r;
}

TEST(NoiseConsistencyRun, ReportCarriesChi2PerFactorTypeAndTheScalesUsed) {
  PipelineConfig c;
  c.input.max_scans = 120;
  c.noise.calibrate_lidar = false;  // the configured scale, reported as used
  const fs::path out = TempDir("plain");
  const RunResult r = RunPipeline(c, LoopDrive(), out.string());
  std::ifstream in(out / "report.json");
  const nlohmann::json j = nlohmann::json::parse(in).at("consistency");
  for (const char* type : {"prior", "lidar", "imu", "gnss"}) {
    const nlohmann::json& t = j.at("by_type").at(type);
    EXPECT_GT(t.at("factors").get<int>(), 0) << type;
    EXPECT_GT(t.at("dof").get<int>(), 0) << type;
    EXPECT_NEAR(t.at("chi2_per_dof").get<double>(),
                t.at("chi2").get<double>() / t.at("dof").get<double>(), 1e-9)
        << type;
    EXPECT_LE(t.at("redundancy").get<double>(), t.at("dof").get<double>() + 1e-6) << type;
    const nlohmann::json& g = t.at("gated");
    EXPECT_LE(g.at("chi2").get<double>(), t.at("chi2").get<double>() + 1e-9) << type;
    EXPECT_LE(g.at("outside_gate").get<int>(), t.at("factors").get<int>()) << type;
  }
  EXPECT_EQ(j.at("by_type").at("lidar").at("factors").get<int>(), r.keyframes - 1);
  EXPECT_FALSE(j.at("lidar_covariance").at("calibrated").get<bool>());
  EXPECT_DOUBLE_EQ(j.at("lidar_covariance").at("lidar_scale_used").get<double>(),
                   c.noise.lidar_covariance_scale);
  // Not calibrated: every axis scale of the lidar odometry is 1.
  const nlohmann::json& axes = j.at("lidar_covariance").at("axis_scales_used");
  EXPECT_EQ(axes.size(), 6u);
  for (const char* a : {"dx", "dy", "dz", "rx", "ry", "rz"}) {
    EXPECT_DOUBLE_EQ(axes.at(a).get<double>(), 1.0) << a;
  }
  // Nor the encoder's densities.
  const nlohmann::json& wheel = j.at("wheel_noise_scales_used");
  EXPECT_EQ(wheel.size(), 3u);
  for (const char* p : {"forward", "lateral", "vertical"}) {
    EXPECT_DOUBLE_EQ(wheel.at(p).get<double>(), 1.0) << p;
  }
  EXPECT_EQ(r.consistency.by_type.at("imu").factors, r.imu_factors);
  // The log's fixes with their error state: the fixes are one type, the error state's prior and
  // links another; this 12 s run has too few fixes to estimate their noise split and keeps it.
  EXPECT_EQ(j.at("by_type").at("gnss").at("factors").get<int>(), r.gnss_factors);
  EXPECT_EQ(j.at("by_type").at("gnss_error").at("factors").get<int>(), r.gnss_factors);
  const nlohmann::json& gn = j.at("gnss_noise");
  EXPECT_TRUE(gn.at("attempted").get<bool>());
  EXPECT_FALSE(gn.at("applied").get<bool>());
  EXPECT_DOUBLE_EQ(gn.at("used").at("correlation_time_s").get<double>(), c.gnss.correlation_time_s);
  EXPECT_DOUBLE_EQ(gn.at("used").at("correlated_scale").get<double>(), c.gnss.correlated_fraction);
  // The console says why the split was kept, and says nothing of an estimate in use.
  bool kept = false, estimated = false;
  for (const std::string& n : r.notes) {
    kept = kept || n.rfind("GNSS noise not calibrated", 0) == 0;
    estimated = estimated || n.rfind("GNSS noise split estimated", 0) == 0;
  }
  EXPECT_TRUE(kept);
  EXPECT_FALSE(estimated);
}

void PrintAblation(const RunResult& r) {
  for (const AblationRow& a : r.ablation) {
    ASSERT_TRUE(a.keyframes_error.available) << a.name;
    std::printf(
        "%-16s APE %.4f m, lidar scale %.3g, loop scale %.3g, loops %d\n", a.name.c_str(),
        a.keyframes_error.ape_rmse_se3,
        a.consistency.by_type.count("lidar") ? a.consistency.by_type.at("lidar").covariance_scale
                                             : 0.0,
        a.consistency.by_type.count("loop") ? a.consistency.by_type.at("loop").covariance_scale
                                            : 0.0,
        a.loops);
  }
}

// With the calibrated scales, no added sensor may make the key frames worse than the variant
// without it by more than 10 % of the APE (SE(3)-aligned, vs the simulator's ground truth).
// The front end here deskews at constant velocity, as before the gyro's deskew was the
// default: with the gyro's deskew (the second run below) this drive's lidar odometry is at
// 2-4 mm, where the IMU and the encoder add 0.5 and 0.8 mm of height error to the 2.3 mm of
// lidar and loops (+22 % and +29 %), which is reported there and not bounded.
TEST(NoiseConsistencyRun, CalibratedAblationAddsNoSensorThatMakesItWorse) {
  PipelineConfig c;
  c.noise.calibrate_lidar = true;
  c.odometry.use_imu_for_deskew = false;
  c.odometry.estimate_gyro_bias = false;
  RunOptions o;
  o.ablation = true;
  const RunResult r = RunPipeline(c, LoopDrive(), TempDir("calibrated").string(), {}, o);
  ASSERT_FALSE(r.calibration.empty());
  // The main run (every factor) calibrated its lidar covariance per axis
  // (noise.calibrate_lidar_axes): the axis scales moved and the overall one stayed.
  const std::map<std::string, double>& last = r.calibration.back().scales;
  bool moved = false;
  std::printf("lidar axis scales:");
  for (const char* a : {"dx", "dy", "dz", "rx", "ry", "rz"}) {
    const double s = last.at(std::string("lidar:") + a);
    std::printf(" %s %.3g", a, s);
    moved = moved || s != 1.0;
  }
  std::printf("\n");
  EXPECT_TRUE(moved);
  EXPECT_DOUBLE_EQ(r.consistency.by_type.at("lidar").covariance_scale, 1.0);
  // The encoder's forward noise is the density the simulated drive states and stays; its
  // lateral and vertical densities, which the drive does not state, were estimated
  // (noise.calibrate_wheel_noise), each on its own, the type's scale staying.
  bool stated = false;
  for (const std::string& n : r.notes) stated = stated || n.find("oxts/noise.txt") != n.npos;
  EXPECT_TRUE(stated);
  EXPECT_DOUBLE_EQ(r.consistency.by_type.at("wheel").covariance_scale, 1.0);
  bool wheel_moved = false;
  std::printf("encoder noise scales:");
  for (const char* p : {"forward", "lateral", "vertical"}) {
    const double s = last.at(std::string("wheel:") + p);
    std::printf(" %s %.3g", p, s);
    if (std::string(p) == "forward") {
      EXPECT_DOUBLE_EQ(s, 1.0);
    }
    wheel_moved = wheel_moved || s != 1.0;
  }
  std::printf("\n");
  EXPECT_TRUE(wheel_moved);
  // chi^2 / redundancy of the factors within each type's gate (the figure the calibration
  // drives to 1) after the final solve: within 0.5-2 for the calibrated types and the IMU,
  // which keeps its configured densities (measured 1.034 lidar, 1.006 IMU, 0.845 wheel). Left
  // out: the prior (its sigmas are loose bounds on a start pose taken from the ground truth,
  // not a noise), the GNSS fixes (13.5 within the gate: this drive's 68 fixes are below
  // gnss.calibration_min_fixes, so the configured split, 99 % slow, stands) and the 7 loops,
  // below noise.calibration_min_factors, which keep the configured covariance: their figure
  // follows how close the rest brings the trajectory (1.257 with one encoder scale, 0.163 with
  // the encoder's densities calibrated, 4 within the gate), and is reported, not bounded.
  for (const char* type : {"lidar", "loop", "imu", "wheel"}) {
    const FactorTypeConsistency& t = r.consistency.by_type.at(type);
    std::printf("%-6s chi2/redundancy %.3f, within the gate %.3f (%d of %d outside)\n", type,
                t.robust_chi2_per_redundancy(), t.gated_chi2_per_redundancy(), t.outside_gate,
                t.factors);
    EXPECT_GT(t.gated_redundancy, 0.0) << type;
    if (std::string(type) == "loop") continue;
    EXPECT_GT(t.gated_chi2_per_redundancy(), 0.5) << type;
    EXPECT_LT(t.gated_chi2_per_redundancy(), 2.0) << type;
  }
  PrintAblation(r);
  // Measured 0.0070 / 0.0129 (loops), 0.0066 / 0.0070 (IMU), 0.0055 / 0.0066 (encoder, its
  // lateral and vertical densities calibrated, the forward one as the drive states it; with one
  // encoder scale it was 0.0075 / 0.0069, +8.7 %), 0.0070 / 0.0070 (GNSS, the closest), 0.0054 /
  // 0.0055 m (all).
  test::ExpectEachAddedSensorNoWorse(r, /*tol=*/0.10);

  // The default front end, the gyro's deskew with its bias estimated from the scans: every row
  // better than the same row deskewed at constant velocity (measured 0.0041 / 0.0023 / 0.0028 /
  // 0.0036 / 0.0024 / 0.0036 m against the rows above, each at least 33 % lower).
  const RunResult& g = DefaultAblation();
  std::printf("with the gyro's deskew (the default):\n");
  PrintAblation(g);
  ASSERT_EQ(g.ablation.size(), r.ablation.size());
  for (size_t i = 0; i < g.ablation.size(); ++i) {
    EXPECT_LT(g.ablation[i].keyframes_error.ape_rmse_se3,
              r.ablation[i].keyframes_error.ape_rmse_se3)
        << g.ablation[i].name;
  }
}

// The default front end's lidar error on these drives is mostly each key frame's own
// (report.json's odometry_error_growth): stated per axis with noise.lidar_jitter_share_xyz and
// _rxyz, the IMU helps where white steps let it hurt. The shares are the ones measured on
// another drive of the same kind (seed 6, rounded: dx 0.94, dy 0.83, dz 0.04, rx 0.93, ry 0.99,
// rz 0.86), not on this one.
TEST(NoiseConsistencyRun, LidarErrorStatedPerAxisLetsTheImuHelp) {
  RunOptions o;
  o.ablation = true;
  const RunResult& white = DefaultAblation();
  // This drive's own figures: forward and the rotations mostly the key frames' own, height
  // accumulating (measured 0.94, 0.00, 0.96 / 0.95 / 0.75).
  ASSERT_TRUE(white.odometry_error_growth_available);
  const eval::ErrorGrowth& g = white.odometry_error_growth;
  std::printf("own share dx %.2f dy %.2f dz %.2f rx %.2f ry %.2f rz %.2f\n", g.axes[0].own_share,
              g.axes[1].own_share, g.axes[2].own_share, g.axes[3].own_share, g.axes[4].own_share,
              g.axes[5].own_share);
  EXPECT_GT(g.axes[0].own_share, 0.8);
  EXPECT_LT(g.axes[2].own_share, 0.3);
  for (int a = 3; a < 6; ++a) EXPECT_GT(g.axes[a].own_share, 0.6) << "axis " << a;
  // The figures are the lidar frame's, the frame the shares are configured in: the same drive
  // with the lidar turned 90 deg about its vertical axis has its forward share on y and the
  // sideways one on x (measured 0.80 / 0.93 / 0.20 against 0.94 / 0.76 / 0.00).
  {
    sim::SimConfig turned = LoopDriveConfig();
    turned.lidar.rpy_b_l_deg.z() = 90.0;
    const std::string drive =
        sim::WriteKittiRaw(sim::SimulateDrive(turned), TempDir("turned_drive").string()).drive_dir;
    const RunResult t = RunPipeline(PipelineConfig{}, drive, TempDir("turned").string());
    ASSERT_TRUE(t.odometry_error_growth_available);
    const eval::ErrorGrowth& h = t.odometry_error_growth;
    std::printf("turned lidar: own share dx %.2f dy %.2f dz %.2f\n", h.axes[0].own_share,
                h.axes[1].own_share, h.axes[2].own_share);
    EXPECT_NEAR(h.axes[1].own_share, g.axes[0].own_share, 0.1);
    EXPECT_NEAR(h.axes[0].own_share, g.axes[1].own_share, 0.1);
    EXPECT_LT(h.axes[2].own_share, 0.3);
  }

  PipelineConfig c;
  c.noise.lidar_jitter_share_xyz = Eigen::Vector3d(0.94, 0.83, 0.04);
  c.noise.lidar_jitter_share_rxyz = Eigen::Vector3d(0.93, 0.99, 0.86);
  const RunResult own = RunPipeline(c, LoopDrive(), TempDir("per_axis").string(), {}, o);
  std::printf("white steps:\n");
  PrintAblation(white);
  std::printf("the key frames' own error per axis:\n");
  PrintAblation(own);
  const auto ape = [](const RunResult& r, const char* slug) {
    return test::AblationRowOf(r, slug).keyframes_error.ape_rmse_se3;
  };
  // White steps: loops 0.0023, + IMU 0.0028 m (+22 %). Stated per axis: 0.0022 and 0.0018 m,
  // the IMU now 18 % better than loops alone and 36 % better than with white steps.
  EXPECT_GT(ape(white, "imu"), ape(white, "loops"));
  EXPECT_LT(ape(own, "imu"), 0.9 * ape(own, "loops"));
  EXPECT_LT(ape(own, "imu"), 0.8 * ape(white, "imu"));
  // The encoder: 0.0036 m with white steps; 0.0022 m per axis, back to loops alone (the
  // simulated city drive's own sideways slip, correlated along its turns, is stated white by the
  // calibrated encoder: README, "Noise model consistency").
  EXPECT_LT(ape(own, "imu_encoder"), 1.1 * ape(own, "loops"));
  EXPECT_LT(ape(own, "imu_encoder"), 0.8 * ape(white, "imu_encoder"));
  EXPECT_LT(ape(own, "all"), 1.1 * ape(own, "loops"));
}

// One share for every axis and the same share given per axis build the same graph.
TEST(NoiseConsistencyRun, OneJitterShareAndTheSameSharePerAxisAgree) {
  PipelineConfig one;
  one.input.max_scans = 200;
  one.noise.lidar_jitter_share = 0.9;
  PipelineConfig each = one;
  each.noise.lidar_jitter_share = 0.0;
  each.noise.lidar_jitter_share_xyz = Eigen::Vector3d::Constant(0.9);
  each.noise.lidar_jitter_share_rxyz = Eigen::Vector3d::Constant(0.9);
  const RunResult a = RunPipeline(one, LoopDrive(), TempDir("one_share").string());
  const RunResult b = RunPipeline(each, LoopDrive(), TempDir("each_share").string());
  ASSERT_TRUE(a.keyframes_error.available);
  EXPECT_GT(a.consistency.by_type.at("lidar_jitter").factors, 0);
  EXPECT_NEAR(a.keyframes_error.ape_rmse_se3, b.keyframes_error.ape_rmse_se3, 1e-12);
  EXPECT_NEAR(a.keyframes_error.rpe_rmse, b.keyframes_error.rpe_rmse, 1e-12);
}

}  // namespace
}  // namespace fusemap::pipeline
