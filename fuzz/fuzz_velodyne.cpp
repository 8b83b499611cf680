// KITTI Velodyne sweeps (io/src/kitti_velodyne.cpp): the bytes as a .bin sweep and as the text
// form of the raw "extract" flavour.
#include "fusemap/io/kitti_velodyne.h"
#include "fuzz_scan_check.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace fusemap;
  const std::string bin = fuzz::TempInput(data, size, "sweep.bin");
  LidarScan scan;
  size_t dropped = 0;
  if (fuzz::TypedErrorOrResult([&] { scan = ReadVelodyneBin(bin, &dropped); })) {
    fuzz::Require(16 * (scan.points.size() + dropped) == size, "points + dropped != size / 16");
    fuzz::RequireFiniteScan(scan, /*keeps_non_finite=*/false);
  }
  const std::string txt = fuzz::TempInput(data, size, "sweep.txt");
  if (fuzz::TypedErrorOrResult([&] { scan = ReadVelodyneTxt(txt); })) {
    fuzz::RequireFiniteScan(scan, /*keeps_non_finite=*/false);
  }
  return 0;
}
