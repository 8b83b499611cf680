// Point Cloud Data (PCD v0.7) files, the format PCL, CloudCompare and RViz read and write.
#pragma once

#include <string>
#include <vector>

#include "fusemap/core/types.h"

namespace fusemap {

/// What a PCD header declares, as read.
struct PcdHeader {
  std::vector<std::string> fields;
  std::vector<int> sizes;   ///< bytes per element
  std::vector<char> types;  ///< 'F' float, 'U' unsigned, 'I' signed
  std::vector<int> counts;  ///< elements per field
  size_t width = 0;
  size_t height = 1;
  size_t points = 0;
  std::string data;  ///< "ascii", "binary" or "binary_compressed"
};

/// Reads a PCD file (DATA ascii, binary or binary_compressed; any field order, extra fields and
/// packed records). x, y, z are required; intensity, ring and a per-point time are taken when
/// present: "time" / "timestamp" (seconds after the scan stamp) or "t" (uint32 ns after the
/// sweep start). Non-finite points are kept as they are (organized clouds hold NaNs); the
/// front end counts and drops them. Throws InputError naming the file and the offending line
/// or field on a malformed header, a missing x/y/z field, a truncated body (or a point count the
/// file cannot hold), a ring outside 0..65535, or a point with finite x/y/z whose intensity or
/// time is not finite.
LidarScan ReadPcd(const std::string& path, PcdHeader* header = nullptr);

/// Writes x y z intensity as float32 in a binary PCD (WIDTH = number of points, HEIGHT 1).
/// Throws InputError when the file cannot be written.
void WritePcdBinary(const std::string& path, const std::vector<LidarPoint>& points);

}  // namespace fusemap
