// Configurations the fuzz target fuzz_sim_config found to escape as a yaml-cpp exception: a key
// that is a list or a map is a ConfigError naming it.
#include <gtest/gtest.h>

#include <string>

#include "fusemap/core/error.h"
#include "fusemap/sim/sim_config.h"

namespace fusemap::sim {
namespace {

std::string FieldOf(const std::string& yaml) {
  try {
    ParseSimConfig(yaml);
  } catch (const ConfigError& e) {
    return e.field();
  }
  return "<no ConfigError>";
}

TEST(SimConfigFuzzRegression, NonScalarKeyIsAConfigError) {
  EXPECT_EQ(FieldOf("{[1]: 2}\n"), "[1]");
  EXPECT_EQ(FieldOf("lidar: {[1]: 2}\n"), "lidar.[1]");
}

}  // namespace
}  // namespace fusemap::sim
