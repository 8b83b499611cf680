// Which topics of a bag fusemap reads: the configured name where one is set, else the one topic
// whose message type the sensor is read from. Pure (works on a bag's topic list), so ROS 1 and
// ROS 2 readers share it.
//
// Per sensor, with the types it accepts (ROS 2 names such as "sensor_msgs/msg/Imu" count as
// "sensor_msgs/Imu"):
//   imu   sensor_msgs/Imu                                 config key input.topic_imu
//   wheel nav_msgs/Odometry or geometry_msgs/TwistStamped input.topic_wheel
//   gnss  sensor_msgs/NavSatFix                           input.topic_gnss
//   lidar sensor_msgs/PointCloud2                         input.topic_lidar
// A configured name must be in the bag with an accepted type (InputError otherwise, listing the
// bag's topics). An empty name takes the one topic with messages of an accepted type; two or
// more are an InputError naming them all and the key to set; none leaves the sensor unread, with
// a note. A bag with none of the four sensors is an InputError.
#pragma once

#include <string>
#include <vector>

#include "fusemap/io/rosbag_reader.h"

namespace fusemap {

/// The topic types of one sensor, for messages ("sensor_msgs/Imu").
struct BagSensorKind {
  const char* name;                ///< "imu", "wheel", "gnss", "lidar"
  const char* config_key;          ///< "input.topic_imu", ...
  std::vector<std::string> types;  ///< accepted message types, ROS 1 spelling
};

/// The four sensors in RosbagTopics order: imu, wheel, gnss, lidar.
const std::vector<BagSensorKind>& BagSensorKinds();

/// "pkg/msg/Type" -> "pkg/Type"; ROS 1 names unchanged.
std::string Ros1TypeName(const std::string& type);

/// The topics to read (see above). `notes` (may be null) receives one line per sensor chosen by
/// type or absent.
RosbagTopics SelectBagTopics(const std::vector<BagTopicInfo>& topics,
                             const RosbagTopics& configured, const std::string& bag_path,
                             std::vector<std::string>* notes);

}  // namespace fusemap
