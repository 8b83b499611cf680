// PCD point clouds (io/src/pcd.cpp): ReadPcd on a file of the bytes.
#include "fusemap/io/pcd.h"
#include "fuzz_scan_check.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace fusemap;
  const std::string path = fuzz::TempInput(data, size, "cloud.pcd");
  LidarScan scan;
  PcdHeader header;
  if (!fuzz::TypedErrorOrResult([&] { scan = ReadPcd(path, &header); })) return 0;
  fuzz::Require(scan.points.size() == header.points, "point count differs from POINTS");
  fuzz::RequireFiniteScan(scan, /*keeps_non_finite=*/true);
  return 0;
}
