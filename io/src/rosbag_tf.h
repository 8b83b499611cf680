// Static transforms of a ROS 1 bag (internal to the bag reader): tf2_msgs/TFMessage read without
// the tf2_msgs package (the message is an array of geometry_msgs/TransformStamped), and the
// transform between two frames of the tree they form.
#pragma once

#include <geometry_msgs/TransformStamped.h>
#include <ros/message_traits.h>
#include <ros/serialization.h>

#include <string>
#include <vector>

#include "fusemap/core/se3.h"
#include "fusemap/io/sensor_log.h"

namespace fusemap::rosbag_detail {

/// tf2_msgs/TFMessage (and tf/tfMessage: the same definition and MD5 sum).
struct TfMessage {
  std::vector<geometry_msgs::TransformStamped> transforms;
};

/// One edge of the tree: the child frame's pose in the parent frame.
struct StaticTransform {
  std::string parent;
  std::string child;
  SE3 T_parent_child;
};

/// The edges of a message, frame names without a leading '/'.
std::vector<StaticTransform> ToStaticTransforms(const TfMessage& msg);

/// "/imu_link" -> "imu_link".
std::string FrameName(const std::string& frame_id);

/// T_target_source through the tree of `edges` (walked in either direction); false when the two
/// frames are not connected (or a name is empty). Equal names give the identity.
bool ResolveTransform(const std::vector<StaticTransform>& edges, const std::string& target,
                      const std::string& source, SE3* T_target_source);

}  // namespace fusemap::rosbag_detail

namespace ros::message_traits {
template <>
struct MD5Sum<fusemap::rosbag_detail::TfMessage> {
  static const char* value() { return "94810edda583a504dfda3829e70d7eec"; }
  static const char* value(const fusemap::rosbag_detail::TfMessage&) { return value(); }
};
template <>
struct DataType<fusemap::rosbag_detail::TfMessage> {
  static const char* value() { return "tf2_msgs/TFMessage"; }
  static const char* value(const fusemap::rosbag_detail::TfMessage&) { return value(); }
};
template <>
struct Definition<fusemap::rosbag_detail::TfMessage> {
  static const char* value();
  static const char* value(const fusemap::rosbag_detail::TfMessage&) { return value(); }
};
}  // namespace ros::message_traits

namespace ros::serialization {
template <>
struct Serializer<fusemap::rosbag_detail::TfMessage> {
  template <typename Stream, typename T>
  inline static void allInOne(Stream& stream, T m) {
    stream.next(m.transforms);
  }
  ROS_DECLARE_ALLINONE_SERIALIZER
};
}  // namespace ros::serialization

namespace fusemap::rosbag_detail {

/// The frame of each sensor's first message ("" when the sensor is not read).
struct SensorFrames {
  std::string imu, lidar, wheel, gnss;
};

/// Sets extrinsics->T_b_l, T_b_o and p_b_a (and has_*) from `edges` where the tree joins the
/// IMU's frame (the body) to the sensor's, and says for each read sensor where its extrinsic
/// came from (`notes`). has_tf: the bag has a /tf_static topic.
void ApplyStaticTransforms(const std::vector<StaticTransform>& edges, bool has_tf,
                           const SensorFrames& frames, Extrinsics* extrinsics,
                           std::vector<std::string>* notes);

}  // namespace fusemap::rosbag_detail
