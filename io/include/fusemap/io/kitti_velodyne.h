// KITTI Velodyne sweeps: `velodyne_points/data/NNNNNNNNNN.bin`, packed little-endian float32
// records (x, y, z, reflectance), 16 bytes per point, in the lidar frame, no per-point time.
#pragma once

#include <string>

#include "fusemap/core/types.h"

namespace fusemap {

/// Reads one KITTI .bin sweep. Points with a non-finite coordinate or intensity are dropped
/// (KITTI's own files have none; a file that does is kept usable rather than rejected).
/// The stamps of the returned scan are 0 and has_point_times is false: the caller sets the
/// stamps from timestamps*.txt, and per-point times are left to the front end (from azimuth).
/// Throws InputError naming the file when it cannot be opened or read, or when its size is not a
/// multiple of 16 bytes.
LidarScan ReadVelodyneBin(const std::string& path);

/// Same, and reports how many non-finite points were dropped.
LidarScan ReadVelodyneBin(const std::string& path, size_t* dropped_non_finite);

/// The text form of the raw "extract" flavour: one `x y z intensity` line per point. Non-finite
/// points are dropped as above; a line without 4 numbers (or with one beyond float range) is an
/// InputError naming file and line.
LidarScan ReadVelodyneTxt(const std::string& path);

}  // namespace fusemap
