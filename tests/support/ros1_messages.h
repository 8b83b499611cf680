// The ROS 1 messages fusemap's bag tests, the fuzz seed bags (fuzz/make_seed_bag.cpp) and the bag
// benchmark write: headers, point fields, point clouds with their point bytes, the inertial,
// wheel and GNSS messages, and tf transforms. Plain functions on the message structs, no test
// framework, so that every program that writes a bag builds its messages the same way.
#pragma once

#include <geometry_msgs/TransformStamped.h>
#include <geometry_msgs/TwistStamped.h>
#include <nav_msgs/Odometry.h>
#include <ros/time.h>
#include <sensor_msgs/Imu.h>
#include <sensor_msgs/NavSatFix.h>
#include <sensor_msgs/PointCloud2.h>
#include <std_msgs/Header.h>

#include <cmath>
#include <cstdint>
#include <cstring>
#include <string>
#include <vector>

#include "fusemap/core/se3.h"

namespace fusemap::test {

inline std_msgs::Header Header(ros::Time stamp, const char* frame) {
  std_msgs::Header h;
  h.stamp = stamp;
  h.frame_id = frame;
  return h;
}
inline std_msgs::Header Header(double s, const char* frame) { return Header(ros::Time(s), frame); }

inline sensor_msgs::PointField Field(const char* name, uint32_t offset, uint8_t datatype) {
  sensor_msgs::PointField f;
  f.name = name;
  f.offset = offset;
  f.datatype = datatype;
  f.count = 1;
  return f;
}

/// A cloud of n points (height 1) with these fields and point_step, its data zeroed.
inline sensor_msgs::PointCloud2 Cloud(const std_msgs::Header& header,
                                      const std::vector<sensor_msgs::PointField>& fields,
                                      uint32_t point_step, uint32_t n) {
  sensor_msgs::PointCloud2 c;
  c.header = header;
  c.height = 1;
  c.width = n;
  c.fields = fields;
  c.point_step = point_step;
  c.row_step = point_step * n;
  c.data.assign(c.row_step, 0);
  return c;
}

/// The bytes of `value` at byte `offset` of point `k`.
template <class T>
void Put(sensor_msgs::PointCloud2& c, uint32_t k, uint32_t offset, const T& value) {
  std::memcpy(&c.data[static_cast<size_t>(k) * c.point_step + offset], &value, sizeof value);
}

/// Fields x y z intensity (float32 at 0, 4, 8, 12), as most drivers lay them out.
inline std::vector<sensor_msgs::PointField> XyziFields() {
  std::vector<sensor_msgs::PointField> f;
  const char* names[] = {"x", "y", "z", "intensity"};
  for (uint32_t i = 0; i < 4; ++i)
    f.push_back(Field(names[i], 4 * i, sensor_msgs::PointField::FLOAT32));
  return f;
}

/// XyziFields, then ring (uint16 at 16) and time (float32 s at 20): point_step 24.
inline std::vector<sensor_msgs::PointField> RingTimeFields() {
  std::vector<sensor_msgs::PointField> f = XyziFields();
  f.push_back(Field("ring", 16, sensor_msgs::PointField::UINT16));
  f.push_back(Field("time", 20, sensor_msgs::PointField::FLOAT32));
  return f;
}

/// The per-point time fields of the lidar drivers (kNone: x y z intensity only).
enum class LidarDriver { kVelodyne, kOuster, kHesai, kLivox, kNone };

/// XyziFields, then the driver's time at 16 (point_step 24): Velodyne "time" (float32 s after
/// the first point), Ouster "t" (uint32 ns after it), Hesai "timestamp" (float64 absolute s),
/// Livox "offset_time" (uint32 ns after it) and its "line" (uint8 at 20).
inline std::vector<sensor_msgs::PointField> DriverFields(LidarDriver d) {
  using sensor_msgs::PointField;
  std::vector<PointField> f = XyziFields();
  if (d == LidarDriver::kVelodyne) f.push_back(Field("time", 16, PointField::FLOAT32));
  if (d == LidarDriver::kOuster) f.push_back(Field("t", 16, PointField::UINT32));
  if (d == LidarDriver::kHesai) f.push_back(Field("timestamp", 16, PointField::FLOAT64));
  if (d == LidarDriver::kLivox) {
    f.push_back(Field("offset_time", 16, PointField::UINT32));
    f.push_back(Field("line", 20, PointField::UINT8));
  }
  return f;
}

/// Point k of a DriverFields cloud fired dt_s after the first point, which fired at stamp_s: its
/// time in the driver's field (and the Livox line).
inline void PutDriverTime(sensor_msgs::PointCloud2& c, uint32_t k, LidarDriver d, double stamp_s,
                          double dt_s, uint8_t line) {
  if (d == LidarDriver::kVelodyne) Put(c, k, 16, static_cast<float>(dt_s));
  if (d == LidarDriver::kOuster || d == LidarDriver::kLivox) {
    Put(c, k, 16, static_cast<uint32_t>(std::llround(dt_s * 1e9)));
  }
  if (d == LidarDriver::kHesai) Put(c, k, 16, stamp_s + dt_s);
  if (d == LidarDriver::kLivox) Put(c, k, 20, line);
}

/// n points with RingTimeFields, time -0.05 .. 0.05 s; point 3 has a NaN x (dropped by the
/// readers).
inline sensor_msgs::PointCloud2 RingTimeCloud(double stamp, int n) {
  sensor_msgs::PointCloud2 c =
      Cloud(Header(stamp, "lidar"), RingTimeFields(), 24, static_cast<uint32_t>(n));
  for (int k = 0; k < n; ++k) {
    float v[4] = {1.0f + k, 2.0f * k, -0.5f, 10.0f + k};
    if (k == 3) v[0] = NAN;  // dropped
    const auto i = static_cast<uint32_t>(k);
    Put(c, i, 0, v);
    Put(c, i, 16, static_cast<uint16_t>(k % 16));
    Put(c, i, 20, -0.05f + 0.1f * k / (n - 1));
  }
  return c;
}

inline sensor_msgs::Imu Imu(const std_msgs::Header& h, double acc_z, double gyro_z = 0.0) {
  sensor_msgs::Imu m;
  m.header = h;
  m.linear_acceleration.z = acc_z;
  m.angular_velocity.z = gyro_z;
  return m;
}

/// Odometry moving forward at `speed` [m/s].
inline nav_msgs::Odometry Odometry(const std_msgs::Header& h, double speed) {
  nav_msgs::Odometry m;
  m.header = h;
  m.twist.twist.linear.x = speed;
  return m;
}

inline geometry_msgs::TwistStamped Twist(const std_msgs::Header& h, double speed) {
  geometry_msgs::TwistStamped m;
  m.header = h;
  m.twist.linear.x = speed;
  return m;
}

/// A fix at (lat, lon, alt) [deg, deg, m]; `covariance` (row-major ENU [m^2]) with type
/// DIAGONAL_KNOWN when given, none (type UNKNOWN) otherwise.
inline sensor_msgs::NavSatFix Fix(const std_msgs::Header& h, double lat, double lon, double alt,
                                  const std::vector<double>& covariance = {}) {
  sensor_msgs::NavSatFix m;
  m.header = h;
  m.latitude = lat;
  m.longitude = lon;
  m.altitude = alt;
  if (covariance.size() == 9) {
    for (size_t i = 0; i < 9; ++i) m.position_covariance[i] = covariance[i];
    m.position_covariance_type = sensor_msgs::NavSatFix::COVARIANCE_TYPE_DIAGONAL_KNOWN;
  }
  return m;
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
