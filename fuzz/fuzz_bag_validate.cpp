// The ROS1 bag structure check (io/src/rosbag_validate.cpp) alone, on a file of the bytes.
#include "fuzz_support.h"
#include "rosbag_validate.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace fusemap;
  const std::string path = fuzz::TempInput(data, size, "input.bag");
  fuzz::TypedErrorOrResult([&] { rosbag_detail::ValidateBagStructure(path); });
  return 0;
}
