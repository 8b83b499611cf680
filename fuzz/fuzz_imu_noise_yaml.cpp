// The IMU noise YAML of `fusemap imu-check` (apps/cmd_imu_check.cpp, ReadNoiseYaml). The reader
// is private to that file, so the file is compiled into this target.
#include "../apps/cmd_imu_check.cpp"
#include "fuzz_support.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace fusemap;
  const std::string path = fuzz::TempInput(data, size, "sensor.yaml");
  ImuNoise noise;
  if (!fuzz::TypedErrorOrResult([&] { noise = app::ReadNoiseYaml(path); })) return 0;
  for (double v : {noise.acc_white, noise.gyro_white, noise.acc_bias_rw, noise.gyro_bias_rw}) {
    fuzz::RequireFinite(v, "noise density");
  }
  return 0;
}
