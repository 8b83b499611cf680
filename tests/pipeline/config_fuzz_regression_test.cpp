// Configurations the fuzz target fuzz_pipeline_config found to escape as a yaml-cpp exception:
// a section name or key that is a list or a map is a ConfigError naming it.
#include <gtest/gtest.h>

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
  return "<no ConfigError>";
}

TEST(PipelineConfigFuzzRegression, NonScalarSectionNameIsAConfigError) {
  EXPECT_EQ(FieldOf("{[1]: 2}\n"), "[1]");
  EXPECT_EQ(FieldOf("? {a: b}\n: 1\n"), "{a: b}");
}

TEST(PipelineConfigFuzzRegression, NonScalarKeyIsAConfigError) {
  EXPECT_EQ(FieldOf("odometry: {? [a, b] : 1}\n"), "odometry.[a, b]");
}

}  // namespace
}  // namespace fusemap::pipeline
