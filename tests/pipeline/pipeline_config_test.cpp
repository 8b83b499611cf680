// The pipeline configuration: defaults, round trip through YAML, and errors that name the field.
#include <gtest/gtest.h>

#include <fstream>
#include <sstream>
#include <string>

#include "fusemap/core/error.h"
#include "fusemap/pipeline/config.h"

namespace fusemap::pipeline {
namespace {

std::string FieldOf(const std::string& yaml) {
  try {
    ParsePipelineConfig(yaml);
  } catch (const ConfigError& e) {
    return e.field();
  }
  return "<no error>";
}

TEST(PipelineConfig, DefaultsAreTheDocumentedOnes) {
  const PipelineConfig c = ParsePipelineConfig("");
  EXPECT_DOUBLE_EQ(c.gnss.rate_hz, 1.0);
  EXPECT_DOUBLE_EQ(c.gnss.sigma_h_m, 1.0);
  EXPECT_DOUBLE_EQ(c.gnss.sigma_v_m, 2.0);
  EXPECT_EQ(c.gnss.seed, 1u);
  EXPECT_TRUE(c.factors.imu && c.factors.gnss && c.factors.loop && c.factors.lidar &&
              c.factors.prior);
}

TEST(PipelineConfig, ReadsValuesOverDefaults) {
  const PipelineConfig c = ParsePipelineConfig(
      "odometry:\n  keyframe_distance_m: 3.5\nfactors:\n  imu: false\nextrinsics:\n  t_b_l: [1, 2, "
      "3]\n");
  EXPECT_DOUBLE_EQ(c.odometry.keyframe_distance_m, 3.5);
  EXPECT_FALSE(c.factors.imu);
  EXPECT_DOUBLE_EQ(c.extrinsics.t_b_l.y(), 2.0);
  EXPECT_DOUBLE_EQ(c.odometry.keyframe_angle_deg, 10.0);  // untouched default
  EXPECT_EQ(c.loop.loss, "cauchy");
  EXPECT_EQ(ParsePipelineConfig("loop:\n  loss: gnc\n").loop.loss, "gnc");
}

TEST(PipelineConfig, YamlRoundTripIsExact) {
  PipelineConfig c;
  c.odometry.keyframe_distance_m = 0.1 + 0.2;  // not representable in few digits
  c.gnss.seed = 12345678901ull;
  c.input.topic_imu = "/a b: c";
  c.noise.imu.acc_white = 1.234567890123e-3;
  const std::string yaml = PipelineConfigToYaml(c);
  const PipelineConfig d = ParsePipelineConfig(yaml);
  EXPECT_EQ(PipelineConfigToYaml(d), yaml);
  EXPECT_EQ(d.odometry.keyframe_distance_m, c.odometry.keyframe_distance_m);
  EXPECT_EQ(d.gnss.seed, c.gnss.seed);
  EXPECT_EQ(d.input.topic_imu, c.input.topic_imu);
}

TEST(PipelineConfig, ErrorsNameTheField) {
  EXPECT_EQ(FieldOf("odometry:\n  keyframe_distanse_m: 2\n"), "odometry.keyframe_distanse_m");
  EXPECT_EQ(FieldOf("odometri:\n  keyframe_distance_m: 2\n"), "odometri");
  EXPECT_EQ(FieldOf("odometry:\n  keyframe_distance_m: -1\n"), "odometry.keyframe_distance_m");
  EXPECT_EQ(FieldOf("gnss:\n  sigma_h_m: 0\n"), "gnss.sigma_h_m");
  EXPECT_EQ(FieldOf("backend:\n  optimize_every: 0\n"), "backend.optimize_every");
  EXPECT_EQ(FieldOf("backend:\n  optimize_every: ten\n"), "backend.optimize_every");
  EXPECT_EQ(FieldOf("factors:\n  imu: maybe\n"), "factors.imu");
  EXPECT_EQ(FieldOf("extrinsics:\n  t_b_l: [1, 2]\n"), "extrinsics.t_b_l");
  EXPECT_EQ(FieldOf("noise:\n  acc_white: .nan\n"), "noise.acc_white");
  EXPECT_EQ(FieldOf("noise:\n  acc_scale_sigma: -0.001\n"), "noise.acc_scale_sigma");
  EXPECT_EQ(FieldOf("noise:\n  gyro_scale_sigma: 0.2\n"), "noise.gyro_scale_sigma");
  EXPECT_EQ(FieldOf("noise:\n  gyro_scale_sigma: .inf\n"), "noise.gyro_scale_sigma");
  EXPECT_EQ(FieldOf("noise:\n  acc_scale_sigma: 0.001\n  gyro_scale_sigma: 0.1\n"), "<no error>");
  EXPECT_EQ(FieldOf("odometry:\n  min_range_m: 50\n  max_range_m: 40\n"), "odometry.max_range_m");
  EXPECT_EQ(FieldOf("loop:\n  loss: median\n"), "loop.loss");
  EXPECT_EQ(FieldOf("noise:\n  wheel_loss: cauchy\n"), "noise.wheel_loss");
  EXPECT_EQ(FieldOf("noise:\n  wheel_loss_scale: 0\n"), "noise.wheel_loss_scale");
  EXPECT_EQ(FieldOf("noise:\n  wheel_loss: none\n"), "<no error>");
  EXPECT_EQ(FieldOf("- a\n- b\n"), "<yaml>");
  EXPECT_EQ(FieldOf("odometry: [1\n"), "<yaml>");
}

TEST(PipelineConfig, LidarElevationOffsetIsChecked) {
  EXPECT_DOUBLE_EQ(ParsePipelineConfig("").lidar.elevation_offset_deg, 0.0);
  EXPECT_FALSE(ParsePipelineConfig("").lidar.estimate_elevation_offset);
  EXPECT_DOUBLE_EQ(
      ParsePipelineConfig("lidar:\n  elevation_offset_deg: 0.2\n").lidar.elevation_offset_deg, 0.2);
  EXPECT_EQ(FieldOf("lidar:\n  elevation_offset_deg: 3\n"), "lidar.elevation_offset_deg");
  EXPECT_EQ(FieldOf("lidar:\n  elevation_offset_deg: high\n"), "lidar.elevation_offset_deg");
  EXPECT_EQ(FieldOf("lidar:\n  elevation_offset_deg: 0.1\n  estimate_elevation_offset: true\n"),
            "lidar.elevation_offset_deg");
  EXPECT_EQ(FieldOf("lidar:\n  estimate_elevation_offset: 2\n"), "lidar.estimate_elevation_offset");
}

TEST(PipelineConfig, LidarTimeOffsetAndJitterShareAreChecked) {
  EXPECT_DOUBLE_EQ(ParsePipelineConfig("").lidar.time_offset_s, 0.0);
  EXPECT_TRUE(ParsePipelineConfig("").lidar.estimate_time_offset);
  EXPECT_DOUBLE_EQ(ParsePipelineConfig("lidar:\n  time_offset_s: -0.004\n").lidar.time_offset_s,
                   -0.004);
  EXPECT_EQ(FieldOf("lidar:\n  time_offset_s: 0.5\n"), "lidar.time_offset_s");
  EXPECT_EQ(FieldOf("lidar:\n  time_offset_scans: 10\n"), "lidar.time_offset_scans");
  EXPECT_DOUBLE_EQ(ParsePipelineConfig("").noise.lidar_jitter_share, 0.0);
  EXPECT_EQ(FieldOf("noise:\n  lidar_jitter_share: 1\n"), "noise.lidar_jitter_share");
  EXPECT_EQ(FieldOf("noise:\n  lidar_jitter_share: -0.1\n"), "noise.lidar_jitter_share");
  // Per axis: all six used as given, none below 0.01, and not beside the one share.
  const PipelineConfig per_axis = ParsePipelineConfig(
      "noise:\n  lidar_jitter_share_xyz: [0.9, 0.5, 0.01]\n  lidar_jitter_share_rxyz: [0.9, 0.8, "
      "0.7]\n");
  Eigen::Matrix<double, 6, 1> f;
  f << 0.9, 0.5, 0.01, 0.9, 0.8, 0.7;
  EXPECT_EQ(per_axis.noise.LidarJitterShares(), f);
  EXPECT_EQ(ParsePipelineConfig("noise:\n  lidar_jitter_share: 0.3\n").noise.LidarJitterShares(),
            (Eigen::Matrix<double, 6, 1>::Constant(0.3)));
  EXPECT_EQ(FieldOf("noise:\n  lidar_jitter_share_xyz: [0.9, 0.5, 0]\n"),
            "noise.lidar_jitter_share_xyz");
  EXPECT_EQ(FieldOf("noise:\n  lidar_jitter_share_rxyz: [0.9, 0.5, 1.0]\n"),
            "noise.lidar_jitter_share_rxyz[2]");
  EXPECT_EQ(FieldOf("noise:\n  lidar_jitter_share: 0.5\n  lidar_jitter_share_xyz: [0.9, 0.5, "
                    "0.5]\n  lidar_jitter_share_rxyz: [0.9, 0.5, 0.5]\n"),
            "noise.lidar_jitter_share");
}

TEST(PipelineConfig, ErrorMessageShowsTheValue) {
  try {
    ParsePipelineConfig("loop:\n  search_radius_m: -3\n");
    FAIL();
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("-3"), std::string::npos) << e.what();
  }
}

TEST(PipelineConfig, EveryKeyIsDocumented) {
  std::ifstream in(std::string(FUSEMAP_SOURCE_DIR) + "/docs/config.md");
  ASSERT_TRUE(in) << "docs/config.md missing";
  std::stringstream doc;
  doc << in.rdbuf();
  std::istringstream yaml(PipelineConfigToYaml(PipelineConfig{}));
  std::string line, section;
  while (std::getline(yaml, line)) {
    if (line.empty()) continue;
    if (line[0] != ' ') {
      section = line.substr(0, line.find(':'));
      continue;
    }
    const std::string key = section + "." + line.substr(2, line.find(':') - 2);
    EXPECT_NE(doc.str().find("`" + key + "`"), std::string::npos)
        << key << " is not in docs/config.md";
  }
}

}  // namespace
}  // namespace fusemap::pipeline
