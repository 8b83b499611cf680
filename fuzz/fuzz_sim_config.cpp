// The simulator configuration (sim/src/sim_config.cpp): ParseSimConfig on the bytes; an accepted
// configuration must validate and read back from its own YAML.
#include "fusemap/sim/sim_config.h"
#include "fuzz_support.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace fusemap;
  sim::SimConfig config;
  if (!fuzz::TypedErrorOrResult(
          [&] { config = sim::ParseSimConfig(std::string(fuzz::AsText(data, size))); })) {
    return 0;
  }
  fuzz::Require(fuzz::TypedErrorOrResult([&] { config.Validate(); }),
                "accepted configuration does not validate");
  const std::string yaml = sim::SimConfigToYaml(config);
  fuzz::Require(fuzz::TypedErrorOrResult([&] { sim::ParseSimConfig(yaml); }),
                "accepted configuration does not read back from its YAML");
  return 0;
}
