// ROS 1 messages the bag tests write: a header, the ring/time point cloud both bag readers are
// tested on, and a tf transform.
#pragma once

#include <geometry_msgs/TransformStamped.h>
#include <ros/time.h>
#include <sensor_msgs/PointCloud2.h>
#include <std_msgs/Header.h>

#include <cmath>
#include <cstdint>
#include <cstring>
#include <string>

#include "fusemap/core/se3.h"

namespace fusemap::test {

inline std_msgs::Header Header(double s, const char* frame) {
  std_msgs::Header h;
  h.stamp = ros::Time(s);
  h.frame_id = frame;
  return h;
}

inline sensor_msgs::PointField Field(const char* name, uint32_t offset, uint8_t datatype) {
  sensor_msgs::PointField f;
  f.name = name;
  f.offset = offset;
  f.datatype = datatype;
  f.count = 1;
  return f;
}

/// n points with fields x y z intensity (float32), ring (uint16), time (float32 s, -0.05 ..
/// 0.05); point 3 has a NaN x (dropped by the readers).
inline sensor_msgs::PointCloud2 RingTimeCloud(double stamp, int n) {
  sensor_msgs::PointCloud2 c;
  c.header = Header(stamp, "lidar");
  c.height = 1;
  c.width = n;
  const char* names[] = {"x", "y", "z", "intensity"};
  for (uint32_t i = 0; i < 4; ++i) {
    c.fields.push_back(Field(names[i], 4 * i, sensor_msgs::PointField::FLOAT32));
  }
  c.fields.push_back(Field("ring", 16, sensor_msgs::PointField::UINT16));
  c.fields.push_back(Field("time", 20, sensor_msgs::PointField::FLOAT32));
  c.point_step = 24;
  c.row_step = c.point_step * n;
  c.is_dense = false;
  c.data.resize(c.row_step);
  for (int k = 0; k < n; ++k) {
    float v[4] = {1.0f + k, 2.0f * k, -0.5f, 10.0f + k};
    if (k == 3) v[0] = NAN;  // dropped
    const uint16_t r = static_cast<uint16_t>(k % 16);
    const float t = -0.05f + 0.1f * k / (n - 1);
    std::memcpy(&c.data[k * 24], v, 16);
    std::memcpy(&c.data[k * 24 + 16], &r, 2);
    std::memcpy(&c.data[k * 24 + 20], &t, 4);
  }
  return c;
}

/// parent <- child as a stamped transform.
inline geometry_msgs::TransformStamped Tf(const std::string& parent, const std::string& child,
                                          const SE3& T, ros::Time stamp) {
  geometry_msgs::TransformStamped t;
  t.header.stamp = stamp;
  t.header.frame_id = parent;
  t.child_frame_id = child;
  t.transform.translation.x = T.p.x();
  t.transform.translation.y = T.p.y();
  t.transform.translation.z = T.p.z();
  t.transform.rotation.x = T.q.x();
  t.transform.rotation.y = T.q.y();
  t.transform.rotation.z = T.q.z();
  t.transform.rotation.w = T.q.w();
  return t;
}

}  // namespace fusemap::test
