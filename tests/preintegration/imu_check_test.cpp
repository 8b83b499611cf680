// The IMU check on a simulated MEMS IMU (consistent NEES, the right noise scale) and on the real
// EuRoC V1_01_easy sequence (residual sizes that a wrong sign or frame would turn into metres).
#include "fusemap/preintegration/imu_check.h"

#include <gtest/gtest.h>

#include "fusemap/core/conventions.h"
#include "fusemap/core/error.h"
#include "fusemap/io/euroc_csv.h"
#include "fusemap/preintegration/imu_scenario.h"
#include "test_support.h"

namespace fusemap {
namespace {

struct SimData {
  std::vector<ImuSample> imu;
  std::vector<NavState> gt;
  ImuNoise noise;
};

SimData Simulate() {
  SimData d;
  const ImuScenario sc = ImuScenario::Circle(30.0, 7.0);
  ImuSimOptions o;
  o.add_noise = true;
  o.noise.acc_white = 0.02;
  o.noise.gyro_white = 0.002;
  o.noise.acc_bias_rw = 0.005;
  o.noise.gyro_bias_rw = 5e-5;
  o.ba0 = Eigen::Vector3d(0.1, -0.05, 0.02);
  o.bg0 = Eigen::Vector3d(0.003, 0.001, -0.002);
  o.seed = 11;
  std::vector<Eigen::Vector3d> ba, bg;
  d.imu = SimulateImu(sc, 0.0, 200.0, o, &ba, &bg);
  d.gt = ScenarioGroundTruth(sc, d.imu, ba, bg, 10);
  d.noise = o.noise;
  return d;
}

TEST(ImuCheck, ConsistentOnASimulatedImuAndRecoversAWrongNoiseScale) {
  const SimData d = Simulate();
  ImuCheckOptions o;
  o.noise = d.noise;
  const ImuCheckResult r = RunImuCheck(d.imu, d.gt, o);
  EXPECT_EQ(r.windows.size(), 400u);
  // 400 windows of a 9-dof chi-square: mean 9 +- 3 sigma = 9 +- 0.64.
  EXPECT_NEAR(r.mean_nees, 9.0, 0.64);
  o.noise = d.noise.Scaled(0.25);
  const ImuCheckResult low = RunImuCheck(d.imu, d.gt, o);
  EXPECT_NEAR(low.suggested_noise_scale, 4.0, 0.2);
  EXPECT_EQ(low.p.median, r.p.median);  // residuals do not depend on the densities
}

TEST(ImuCheck, RejectsABadWindowAndDataThatDoNotOverlap) {
  const SimData d = Simulate();
  ImuCheckOptions o;
  o.window_s = -1.0;
  EXPECT_THROW(RunImuCheck(d.imu, d.gt, o), ConfigError);
  o.window_s = 500.0;
  EXPECT_THROW(RunImuCheck(d.imu, d.gt, o), Error);
}

TEST(ImuCheck, PercentilesInterpolateLikeNumpy) {
  const Percentiles p = ComputePercentiles({4.0, 1.0, 3.0, 2.0, 5.0});
  EXPECT_DOUBLE_EQ(p.median, 3.0);
  EXPECT_DOUBLE_EQ(p.p95, 4.8);
  EXPECT_DOUBLE_EQ(p.max, 5.0);
}

TEST(ImuCheckRealData, EurocV1_01_easyHalfSecondWindows) {
  FUSEMAP_REQUIRE_DATA("euroc/V1_01_easy/mav0/imu0/data.csv");
  const auto imu = ReadEurocImu((test::DataDir() / "euroc/V1_01_easy/mav0/imu0/data.csv").string());
  const auto gt = ReadEurocGroundTruth(
      (test::DataDir() / "euroc/V1_01_easy/V1_01_easy_groundtruth_20hz_openvins.csv").string());
  ImuCheckOptions o;  // window 0.5 s; ADIS16448 datasheet densities are the defaults
  const ImuCheckResult r = RunImuCheck(imu, gt, o);
  EXPECT_GT(r.windows.size(), 250u);
  EXPECT_LT(r.p.median, 0.02);
  EXPECT_LT(r.theta_deg.median, 0.2);
  EXPECT_LT(r.v.median, 0.05);
  RecordProperty("median_r_p_m", std::to_string(r.p.median));
  RecordProperty("median_r_theta_deg", std::to_string(r.theta_deg.median));
  RecordProperty("median_r_v_mps", std::to_string(r.v.median));
  RecordProperty("mean_nees", std::to_string(r.mean_nees));
}

}  // namespace
}  // namespace fusemap
