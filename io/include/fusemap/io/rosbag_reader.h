// ROS1 bag input (read through Debian's rosbag_storage library; no ROS install, no roscore).
//
// By topic name, reads sensor_msgs/Imu, nav_msgs/Odometry or geometry_msgs/TwistStamped
// (twist.linear.x is the encoder's forward speed), sensor_msgs/NavSatFix and
// sensor_msgs/PointCloud2 into the same SensorLog as every other reader. Scans stay in the bag:
// the log's loader reopens it and reads the one message when a scan is loaded.
//
// Every failure (missing file, truncated or corrupt bag, a configured topic the bag lacks, a
// topic of an unsupported type, a bad message) is an InputError naming the bag and the reason;
// ROS types never appear in this header.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "fusemap/io/sensor_log.h"

namespace fusemap {

/// Topic names to read; an empty name is not read (or, with RosbagOptions::select_by_type, is
/// chosen by message type: fusemap/io/topic_select.h).
struct RosbagTopics {
  std::string imu;    ///< sensor_msgs/Imu
  std::string wheel;  ///< nav_msgs/Odometry or geometry_msgs/TwistStamped
  std::string gnss;   ///< sensor_msgs/NavSatFix
  std::string lidar;  ///< sensor_msgs/PointCloud2
};

/// Which stamp a message gets: its header stamp (sensor time) or the time the bag recorded it.
enum class BagStamp { kHeader, kRecord };

struct RosbagOptions {
  RosbagTopics topics;
  BagStamp stamp = BagStamp::kHeader;
  Extrinsics extrinsics;  ///< copied into the log (bags carry no calibration fusemap reads)
  /// Standard deviation used for fixes whose covariance type is "unknown" or all zero [m].
  double gnss_unknown_sigma_m = 5.0;
  /// true: an empty topic name takes the bag's one topic of that sensor's type (SelectBagTopics),
  /// and the log's notes say which; false: an empty name is not read.
  bool select_by_type = false;
};

/// Reads the configured topics of the bag at `path`. Each sensor's samples are sorted by stamp
/// (stable). GnssFix::status is NavSatStatus.status + 1 (0 no fix, 1 fix, 2 SBAS, 3 GBAS); its
/// cov_enu is the message's ENU position covariance. Lidar points keep x y z, intensity (0 when
/// absent), ring (`ring`, else Livox's `line`; 0 when absent) and their time after the scan
/// stamp from the first of `time` (Velodyne, float32 s), `t` (Ouster, uint32 ns), `offset_time`
/// (Livox, uint32 ns) and `timestamp` (Hesai, float64 s): float fields are seconds after the
/// stamp, or absolute seconds (or nanoseconds) when the value is nearer the stamp than zero;
/// integer fields are nanoseconds after the stamp. A cloud without any of them is not deskewed
/// (one note says so).
/// Non-finite points are dropped.
///
/// Extrinsics: when the bag has /tf_static (tf2_msgs/TFMessage), the transforms between the IMU
/// message's frame and the cloud's, the odometry's child frame and the fix's frame give T_b_l,
/// T_b_o and p_b_a (Extrinsics::has_*); the others keep options.extrinsics, with a note.
SensorLog ReadRosbag(const std::string& path, const RosbagOptions& options);

/// One topic of a bag, from the bag's index (record times).
struct BagTopicInfo {
  std::string topic;
  std::string type;
  size_t count = 0;
  int64_t t_first_ns = 0;
  int64_t t_last_ns = 0;
  double rate_hz = 0.0;  ///< (count - 1) / (t_last - t_first); 0 below two messages
};

struct BagInfo {
  std::string path;
  int64_t t_begin_ns = 0;
  int64_t t_end_ns = 0;
  size_t messages = 0;
  uint64_t size_bytes = 0;
  std::vector<BagTopicInfo> topics;  ///< sorted by topic name
};

/// Topics, types, counts and rates of a bag (reads the index only).
BagInfo ReadBagInfo(const std::string& path);

}  // namespace fusemap
