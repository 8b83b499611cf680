// The simulator's configuration: defaults valid, YAML round trip, and bad values name the field.
#include "fusemap/sim/sim_config.h"

#include <gtest/gtest.h>

#include "fusemap/core/error.h"

namespace fusemap::sim {
namespace {

std::string FieldOf(const std::string& yaml) {
  try {
    ParseSimConfig(yaml);
  } catch (const ConfigError& e) {
    return e.field();
  }
  return "<no error>";
}

TEST(SimConfig, DefaultsAreValidAndRoundTripThroughYaml) {
  SimConfig c;
  EXPECT_NO_THROW(c.Validate());
  c.seed = 42;
  c.lidar.azimuth_res_deg = 0.4;
  c.gnss.outages = {{10.0, 25.5}, {60.0, 61.0}};
  c.gnss.p_b_a = {0.1, -0.2, 0.9};
  c.city.look_alike = true;
  const std::string y = SimConfigToYaml(c);
  const SimConfig back = ParseSimConfig(y);
  EXPECT_EQ(SimConfigToYaml(back), y);
  EXPECT_EQ(back.seed, 42u);
  EXPECT_TRUE(back.city.look_alike);
  ASSERT_EQ(back.gnss.outages.size(), 2u);
  EXPECT_DOUBLE_EQ(back.gnss.outages[0][1], 25.5);
  EXPECT_DOUBLE_EQ(back.gnss.p_b_a.z(), 0.9);
}

TEST(SimConfig, EmptyYamlGivesTheDefaults) {
  EXPECT_EQ(SimConfigToYaml(ParseSimConfig("")), SimConfigToYaml(SimConfig{}));
  EXPECT_EQ(ParseSimConfig("lidar:\n  beams: 16\n").lidar.beams, 16);
}

TEST(SimConfig, BadValuesNameTheField) {
  EXPECT_EQ(FieldOf("lidar:\n  azimuth_res_deg: -1\n"), "lidar.azimuth_res_deg");
  EXPECT_EQ(FieldOf("lidar:\n  beams: 65\n"), "lidar.beams");
  EXPECT_EQ(FieldOf("lidar:\n  bogus: 1\n"), "lidar.bogus");
  EXPECT_EQ(FieldOf("colour: red\n"), "colour");
  EXPECT_EQ(FieldOf("imu:\n  rate_hz: fast\n"), "imu.rate_hz");
  EXPECT_EQ(FieldOf("imu:\n  acc_white: -0.1\n"), "imu.acc_white");
  EXPECT_EQ(FieldOf("gnss:\n  outages: [[5, 2]]\n"), "gnss.outages");
  EXPECT_EQ(FieldOf("gnss:\n  rate_hz: 0\n"), "gnss.rate_hz");
  EXPECT_EQ(FieldOf("gnss:\n  p_b_a: [1, 2]\n"), "gnss.p_b_a");
  EXPECT_EQ(FieldOf("city:\n  terrain_amplitude_m: 40\n"), "city.terrain_amplitude_m");
  EXPECT_EQ(FieldOf("city: 3\n"), "city");
  EXPECT_EQ(FieldOf("trajectory:\n  format: csv\n"), "trajectory.format");
  EXPECT_EQ(FieldOf("date: 2030-01-01\n"), "date");
  EXPECT_EQ(FieldOf("world:\n  tree_prob: 1.5\n"), "world.tree_prob");
  EXPECT_EQ(FieldOf("seed: [1]\n"), "seed");
  EXPECT_EQ(FieldOf("a: [\n"), "<yaml>");
}

TEST(SimConfig, MessageNamesTheValue) {
  try {
    ParseSimConfig("lidar:\n  max_range_m: 1000\n");
    FAIL() << "no error";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("1000"), std::string::npos) << e.what();
  }
}

TEST(SimConfig, MissingFileIsAnInputError) {
  EXPECT_THROW(LoadSimConfig("/nonexistent/sim.yaml"), InputError);
}

}  // namespace
}  // namespace fusemap::sim
