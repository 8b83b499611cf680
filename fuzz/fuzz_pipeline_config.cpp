// The pipeline configuration (pipeline/src/config.cpp): ParsePipelineConfig on the bytes; an
// accepted configuration must validate and read back from its own YAML.
#include "fusemap/pipeline/config.h"
#include "fuzz_support.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace fusemap;
  pipeline::PipelineConfig config;
  if (!fuzz::TypedErrorOrResult(
          [&] { config = pipeline::ParsePipelineConfig(std::string(fuzz::AsText(data, size))); })) {
    return 0;
  }
  fuzz::Require(fuzz::TypedErrorOrResult([&] { config.Validate(); }),
                "accepted configuration does not validate");
  const std::string yaml = pipeline::PipelineConfigToYaml(config);
  fuzz::Require(fuzz::TypedErrorOrResult([&] { pipeline::ParsePipelineConfig(yaml); }),
                "accepted configuration does not read back from its YAML");
  return 0;
}
