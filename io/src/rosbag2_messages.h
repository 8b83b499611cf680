// The ROS 2 messages the bag reader decodes from CDR (internal to the ROS 2 bag reader). Only the
// fields fusemap uses are kept; every other field is still read, so the layout is checked whole.
#pragma once

#include <sensor_msgs/PointCloud2.h>

#include <array>
#include <cstdint>
#include <string>

#include "cdr_reader.h"

namespace fusemap::rosbag2_detail {

constexpr const char* kImuType = "sensor_msgs/msg/Imu";
constexpr const char* kOdometryType = "nav_msgs/msg/Odometry";
constexpr const char* kTwistType = "geometry_msgs/msg/TwistStamped";
constexpr const char* kTwistCovType = "geometry_msgs/msg/TwistWithCovarianceStamped";
constexpr const char* kFixType = "sensor_msgs/msg/NavSatFix";
constexpr const char* kCloudType = "sensor_msgs/msg/PointCloud2";

/// std_msgs/msg/Header: builtin_interfaces/Time (int32 sec, uint32 nanosec) and frame_id.
struct Header {
  int32_t sec = 0;
  uint32_t nanosec = 0;
  std::string frame_id;
  bool IsZero() const { return sec == 0 && nanosec == 0; }
  int64_t StampNs() const { return static_cast<int64_t>(sec) * 1000000000 + nanosec; }
};

struct ImuMsg {
  Header header;
  std::array<double, 3> angular_velocity{};
  std::array<double, 3> linear_acceleration{};
};

/// The forward speed of nav_msgs/Odometry (twist.twist.linear.x), geometry_msgs/TwistStamped
/// (twist.linear.x) or geometry_msgs/TwistWithCovarianceStamped (twist.twist.linear.x).
struct SpeedMsg {
  Header header;
  double linear_x = 0.0;
};

struct NavSatFixMsg {
  Header header;
  int8_t status = 0;  ///< NavSatStatus.status: -1 no fix, 0 fix, 1 SBAS, 2 GBAS
  double latitude = 0.0, longitude = 0.0, altitude = 0.0;
  std::array<double, 9> position_covariance{};  ///< row-major ENU [m^2]
  uint8_t position_covariance_type = 0;         ///< 0 unknown, 1 approximated, 2 diagonal, 3 known
};

ImuMsg DecodeImu(CdrReader& in);
NavSatFixMsg DecodeNavSatFix(CdrReader& in);
/// `type` is one of kOdometryType, kTwistType, kTwistCovType.
SpeedMsg DecodeSpeed(CdrReader& in, const std::string& type);
/// Fills the ROS 1 message struct the point-cloud decoder shared with the ROS 1 reader takes
/// (its header stays default: the ROS 2 header is returned instead).
Header DecodeCloud(CdrReader& in, sensor_msgs::PointCloud2& out);

}  // namespace fusemap::rosbag2_detail
