#include "rosbag_messages_ros1.h"

#include <geometry_msgs/TwistStamped.h>
#include <nav_msgs/Odometry.h>
#include <sensor_msgs/Imu.h>
#include <sensor_msgs/NavSatFix.h>
#include <sensor_msgs/PointCloud2.h>

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "fusemap/core/conventions.h"

namespace fusemap::rosbag_detail {
namespace {

// The largest of three diagonal variances, 0 when the message states none (ROS: element 0 is
// -1 for "unknown", all zero for "not given").
double MaxVariance(double a, double b, double c) {
  if (!(a > 0) || !(b > 0) || !(c > 0) || !std::isfinite(a + b + c)) return 0.0;
  return std::max({a, b, c});
}
double Variance(double a) { return a > 0 && std::isfinite(a) ? a : 0.0; }

// Mean sample interval of a sorted stream [s]; 0 below two samples.
template <typename T>
double MeanInterval(const std::vector<T>& v) {
  if (v.size() < 2) return 0.0;
  return NsToSec(v.back().t_ns - v.front().t_ns) / static_cast<double>(v.size() - 1);
}

}  // namespace

std::string MessageReader::Where(const std::string& topic, size_t n) const {
  return "topic " + topic + ", message " + std::to_string(n);
}

int64_t MessageReader::Stamp(const std_msgs::Header& header, const rosbag::MessageInstance& m,
                             const std::string& where) const {
  if (options.stamp == BagStamp::kRecord) return ToNs(m.getTime());
  if (header.stamp.isZero()) {
    throw InputError(path, 0, where + ": header stamp is zero (use the record stamp for this bag)");
  }
  return ToNs(header.stamp);
}

void MessageReader::Imu(const rosbag::MessageInstance& m, size_t n, SensorLog& log) const {
  const std::string where = Where(m.getTopic(), n);
  const auto msg = Instantiate<sensor_msgs::Imu>(m, where);
  ImuSample s;
  s.t_ns = Stamp(msg->header, m, where);
  s.acc = {msg->linear_acceleration.x, msg->linear_acceleration.y, msg->linear_acceleration.z};
  s.gyro = {msg->angular_velocity.x, msg->angular_velocity.y, msg->angular_velocity.z};
  if (!s.acc.allFinite() || !s.gyro.allFinite()) {
    throw InputError(path, 0, where + ": IMU values are not finite");
  }
  log.imu.push_back(s);
}

void MessageReader::Wheel(const rosbag::MessageInstance& m, size_t n, SensorLog& log) const {
  const std::string where = Where(m.getTopic(), n);
  WheelSpeed w;
  if (m.getDataType() == kOdometryType) {
    const auto msg = Instantiate<nav_msgs::Odometry>(m, where);
    w.t_ns = Stamp(msg->header, m, where);
    w.speed = msg->twist.twist.linear.x;
  } else {
    const auto msg = Instantiate<geometry_msgs::TwistStamped>(m, where);
    w.t_ns = Stamp(msg->header, m, where);
    w.speed = msg->twist.linear.x;
  }
  if (!std::isfinite(w.speed)) throw InputError(path, 0, where + ": speed is not finite");
  log.wheel.push_back(w);
}

void MessageReader::Fix(const rosbag::MessageInstance& m, size_t n, SensorLog& log) const {
  const std::string where = Where(m.getTopic(), n);
  const auto msg = Instantiate<sensor_msgs::NavSatFix>(m, where);
  GnssFix f;
  f.t_ns = Stamp(msg->header, m, where);
  f.status = std::max(0, msg->status.status + 1);
  f.lat_deg = msg->latitude;
  f.lon_deg = msg->longitude;
  f.alt_m = msg->altitude;
  const bool finite =
      std::isfinite(f.lat_deg) && std::isfinite(f.lon_deg) && std::isfinite(f.alt_m);
  if (!finite) {
    if (f.status == 0) return;  // "no fix" messages with NaN positions carry nothing
    throw InputError(path, 0, where + ": position is not finite but the status says fix");
  }
  if (std::abs(f.lat_deg) > 90.0 || std::abs(f.lon_deg) > 180.0) {
    throw InputError(path, 0,
                     where + ": latitude / longitude out of range: " + std::to_string(f.lat_deg) +
                         ", " + std::to_string(f.lon_deg));
  }
  const Eigen::Matrix3d cov = Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>(
      msg->position_covariance.data());
  const bool unknown =
      msg->position_covariance_type == sensor_msgs::NavSatFix::COVARIANCE_TYPE_UNKNOWN ||
      cov.isZero(0.0);
  if (unknown) {
    const double s = options.gnss_unknown_sigma_m;
    f.cov_enu = Eigen::Matrix3d::Identity() * s * s;
  } else {
    if (!cov.allFinite() || (cov.diagonal().array() <= 0.0).any()) {
      throw InputError(path, 0, where + ": position covariance is not finite or not positive");
    }
    // Halves first: cov + cov^T overflows to inf for entries near the largest double.
    f.cov_enu = 0.5 * cov + 0.5 * cov.transpose();
  }
  log.gnss.push_back(f);
}

void RecordFrame(const rosbag::MessageInstance& m, const RosbagTopics& t, SensorFrames* frames,
                 StatedVariance* var) {
  const std::string& topic = m.getTopic();
  if (topic == t.imu) {
    const auto msg = m.instantiate<sensor_msgs::Imu>();
    if (!msg) return;
    frames->imu = msg->header.frame_id;
    const auto& g = msg->angular_velocity_covariance;
    const auto& a = msg->linear_acceleration_covariance;
    var->gyro = MaxVariance(g[0], g[4], g[8]);
    var->acc = MaxVariance(a[0], a[4], a[8]);
  }
  if (topic == t.lidar) {
    const auto msg = m.instantiate<sensor_msgs::PointCloud2>();
    if (!msg) return;
    frames->lidar = msg->header.frame_id;
  }
  if (topic == t.gnss) {
    const auto msg = m.instantiate<sensor_msgs::NavSatFix>();
    if (!msg) return;
    frames->gnss = msg->header.frame_id;
  }
  if (topic == t.wheel) {
    if (m.getDataType() == kOdometryType) {
      const auto msg = m.instantiate<nav_msgs::Odometry>();
      if (!msg) return;
      frames->wheel = msg->child_frame_id.empty() ? msg->header.frame_id : msg->child_frame_id;
      var->speed = Variance(msg->twist.covariance[0]);
      var->lateral = Variance(msg->twist.covariance[7]);
      var->vertical = Variance(msg->twist.covariance[14]);
    } else if (const auto msg = m.instantiate<geometry_msgs::TwistStamped>()) {
      frames->wheel = msg->header.frame_id;
    }
  }
}

StatedNoise StatedDensities(const StatedVariance& var, const SensorLog& log) {
  StatedNoise n;
  const double dt_imu = MeanInterval(log.imu), dt_wheel = MeanInterval(log.wheel);
  n.gyro_white = std::sqrt(var.gyro * dt_imu);
  n.acc_white = std::sqrt(var.acc * dt_imu);
  n.wheel_speed = std::sqrt(var.speed * dt_wheel);
  n.wheel_lateral = std::sqrt(var.lateral * dt_wheel);
  n.wheel_vertical = std::sqrt(var.vertical * dt_wheel);
  char text[400];
  std::snprintf(text, sizeof(text),
                "stated by the bag's first messages: IMU angular velocity variance %g (rad/s)^2 "
                "and linear acceleration %g (m/s^2)^2 at %.1f Hz; odometry twist variances %g, "
                "%g, %g (m/s)^2 (x, y, z) at %.1f Hz (0: none)",
                var.gyro, var.acc, dt_imu > 0 ? 1.0 / dt_imu : 0.0, var.speed, var.lateral,
                var.vertical, dt_wheel > 0 ? 1.0 / dt_wheel : 0.0);
  n.source = text;
  return n;
}

}  // namespace fusemap::rosbag_detail
