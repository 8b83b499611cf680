// KITTI time stamps (io/src/kitti_time.cpp): ReadKittiTimestamps on a file of the bytes, and the
// bytes as one stamp in seconds (ParseSecondsToNs, the form of KITTI odometry's times.txt).
#include "fusemap/io/kitti_time.h"
#include "fuzz_support.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace fusemap;
  const std::string path = fuzz::TempInput(data, size, "timestamps.txt");
  fuzz::TypedErrorOrResult([&] { ParseSecondsToNs(fuzz::AsText(data, size)); });
  std::vector<int64_t> stamps;
  if (!fuzz::TypedErrorOrResult([&] { stamps = ReadKittiTimestamps(path); })) return 0;
  for (size_t i = 1; i < stamps.size(); ++i) {
    fuzz::Require(stamps[i] >= stamps[i - 1], "accepted stamps decrease");
  }
  return 0;
}
