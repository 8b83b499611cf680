// ROS 2 bag input: a rosbag2 folder (metadata.yaml and its sqlite3 .db3 storage files) read
// through Debian's libsqlite3, the CDR messages decoded here (no ROS 2 install).
//
// Reads the same topics into the same SensorLog as the ROS 1 reader (rosbag_reader.h), with
// the ROS 2 names of the same types: sensor_msgs/msg/Imu, nav_msgs/msg/Odometry,
// geometry_msgs/msg/TwistStamped or geometry_msgs/msg/TwistWithCovarianceStamped (forward speed
// = twist linear.x), sensor_msgs/msg/NavSatFix and sensor_msgs/msg/PointCloud2. Messages are
// read in timestamp order over all storage files; scans stay in the .db3 file, and the log's
// loader reads the one message by its id when a scan is loaded.
//
// Every failure is an InputError naming the file at fault (metadata.yaml or a .db3 file): a
// folder without metadata.yaml, a missing or non-sqlite storage file, a storage other than
// sqlite3, compression, a configured topic the bag lacks or of an unsupported type or not CDR,
// a CDR message cut short (naming the topic and the message index) or with bad values.
#pragma once

#include <string>

#include "fusemap/io/rosbag_reader.h"
#include "fusemap/io/sensor_log.h"

namespace fusemap {

/// True when `path` is a folder (a ROS 2 bag is one, a ROS 1 bag a file), a .db3 file or a
/// metadata.yaml: the paths ReadRosbag2 / ReadRosbag2Info take (nothing is parsed).
bool LooksLikeRosbag2(const std::string& path);

/// Reads the configured topics of the ROS 2 bag at `path` (its folder, its metadata.yaml or one
/// of its .db3 files). Same options, stamps, sorting and checks as ReadRosbag: BagStamp::kRecord
/// takes the storage's receive timestamp.
SensorLog ReadRosbag2(const std::string& path, const RosbagOptions& options);

/// Topics (ROS 2 type names), counts and rates of the bag, from the storage's topics table and
/// message timestamps (no message is decoded). size_bytes sums the storage files.
BagInfo ReadRosbag2Info(const std::string& path);

}  // namespace fusemap
