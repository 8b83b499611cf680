// PLY point clouds (io/src/ply.cpp): ReadPly on a file of the bytes.
#include "fusemap/io/ply.h"
#include "fuzz_scan_check.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace fusemap;
  const std::string path = fuzz::TempInput(data, size, "cloud.ply");
  LidarScan scan;
  if (!fuzz::TypedErrorOrResult([&] { scan = ReadPly(path); })) return 0;
  fuzz::RequireFiniteScan(scan, /*keeps_non_finite=*/false);
  return 0;
}
