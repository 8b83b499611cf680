// sensor_msgs/PointCloud2 to LidarScan (internal to the bag reader).
#pragma once

#include <sensor_msgs/PointCloud2.h>

#include <cstdint>
#include <string>

#include "fusemap/core/types.h"

namespace fusemap::rosbag_detail {

/// The per-point time field: the first of `time` (Velodyne), `t` (Ouster), `offset_time` (Livox),
/// `timestamp` (Hesai); null when the cloud has none.
const sensor_msgs::PointField* PointTimeField(const sensor_msgs::PointCloud2& msg);
/// "field 't' (nanoseconds after the stamp)"; empty when the cloud has no time field.
std::string DescribePointTime(const sensor_msgs::PointCloud2& msg);

/// Decodes x y z (required), intensity, ring (`ring`, else `line`) and the per-point time
/// (PointTimeField; ReadRosbag's header gives the units) of a cloud stamped stamp_ns. Throws
/// InputError(file, 0, ...) naming `where` on a malformed cloud.
LidarScan DecodePointCloud2(const sensor_msgs::PointCloud2& msg, int64_t stamp_ns,
                            const std::string& file, const std::string& where);

}  // namespace fusemap::rosbag_detail
