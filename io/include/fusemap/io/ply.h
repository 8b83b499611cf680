// Stanford PLY point files (binary little endian): vertices with x y z intensity (float32).
#pragma once

#include <string>
#include <vector>

#include "fusemap/core/types.h"

namespace fusemap {

/// Writes the points as a binary little-endian PLY with `property float x, y, z, intensity`.
/// Throws InputError when the file cannot be written.
void WritePlyBinary(const std::string& path, const std::vector<LidarPoint>& points);

/// Reads a PLY written by WritePlyBinary (or any binary little-endian / ascii PLY whose vertex
/// element has float x, y, z and optionally intensity; other vertex properties are skipped).
/// Throws InputError naming the file on a malformed header, more vertices than the file holds,
/// a truncated body, or a vertex whose x, y, z or intensity is not a finite float.
LidarScan ReadPly(const std::string& path);

}  // namespace fusemap
