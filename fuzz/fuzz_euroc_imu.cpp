// EuRoC IMU CSV (io/src/euroc_csv.cpp): ReadEurocImu on a file of the bytes.
#include "fusemap/io/euroc_csv.h"
#include "fuzz_support.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace fusemap;
  const std::string path = fuzz::TempInput(data, size, "imu0.csv");
  std::vector<ImuSample> imu;
  if (!fuzz::TypedErrorOrResult([&] { imu = ReadEurocImu(path); })) return 0;
  fuzz::Require(!imu.empty(), "accepted IMU file without samples");
  for (size_t i = 0; i < imu.size(); ++i) {
    fuzz::RequireFinite(imu[i].acc, "specific force");
    fuzz::RequireFinite(imu[i].gyro, "angular rate");
    fuzz::Require(i == 0 || imu[i].t_ns > imu[i - 1].t_ns, "IMU stamps do not increase");
  }
  return 0;
}
