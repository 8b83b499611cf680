// The ROS 1 messages fusemap reads from a bag, decoded into the SensorLog's samples:
// sensor_msgs/Imu, nav_msgs/Odometry or geometry_msgs/TwistStamped (the wheel speed) and
// sensor_msgs/NavSatFix; and, from each sensor's first message, its frame and the noise it
// states. Point clouds are decoded in rosbag_pointcloud.h.
#pragma once

#include <rosbag/message_instance.h>
#include <std_msgs/Header.h>

#include <boost/shared_ptr.hpp>
#include <cstdint>
#include <string>

#include "fusemap/core/error.h"
#include "fusemap/io/rosbag_reader.h"
#include "fusemap/io/sensor_log.h"
#include "rosbag_tf.h"

namespace fusemap::rosbag_detail {

inline constexpr const char* kImuType = "sensor_msgs/Imu";
inline constexpr const char* kOdometryType = "nav_msgs/Odometry";
inline constexpr const char* kTwistType = "geometry_msgs/TwistStamped";
inline constexpr const char* kFixType = "sensor_msgs/NavSatFix";
inline constexpr const char* kCloudType = "sensor_msgs/PointCloud2";

inline int64_t ToNs(const ros::Time& t) { return static_cast<int64_t>(t.toNSec()); }

/// Decodes one bag's messages; every error is an InputError naming the bag, the topic and the
/// message's index on it.
struct MessageReader {
  const std::string& path;
  const RosbagOptions& options;

  std::string Where(const std::string& topic, size_t n) const;

  /// The header stamp, or the record stamp when options.stamp says so.
  int64_t Stamp(const std_msgs::Header& header, const rosbag::MessageInstance& m,
                const std::string& where) const;

  template <typename Msg>
  boost::shared_ptr<Msg> Instantiate(const rosbag::MessageInstance& m,
                                     const std::string& where) const {
    boost::shared_ptr<Msg> msg = m.instantiate<Msg>();
    if (!msg) {
      throw InputError(path, 0,
                       where + ": the message (" + m.getDataType() + ", md5 " + m.getMD5Sum() +
                           ") does not match this reader's definition");
    }
    return msg;
  }

  void Imu(const rosbag::MessageInstance& m, size_t n, SensorLog& log) const;
  void Wheel(const rosbag::MessageInstance& m, size_t n, SensorLog& log) const;
  void Fix(const rosbag::MessageInstance& m, size_t n, SensorLog& log) const;
};

/// Per-sample variances of the first IMU and odometry messages (0: not stated).
struct StatedVariance {
  double gyro = 0, acc = 0, speed = 0, lateral = 0, vertical = 0;
};

/// The frame of the first message of a sensor's topic (the header's frame; for odometry the
/// child frame, the one the twist is given in) and the variances it states. A message that does
/// not instantiate is left to the sensor's reader, which says why.
void RecordFrame(const rosbag::MessageInstance& m, const RosbagTopics& t, SensorFrames* frames,
                 StatedVariance* var);

/// Per-sample variance * sample interval = the white-noise density squared, with a sentence
/// saying what the bag stated.
StatedNoise StatedDensities(const StatedVariance& var, const SensorLog& log);

}  // namespace fusemap::rosbag_detail
