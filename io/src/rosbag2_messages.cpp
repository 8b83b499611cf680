#include "rosbag2_messages.h"

#include <cstring>

namespace fusemap::rosbag2_detail {
namespace {

Header DecodeHeader(CdrReader& in) {
  Header h;
  h.sec = in.I32("header.stamp.sec");
  h.nanosec = in.U32("header.stamp.nanosec");
  h.frame_id = in.String("header.frame_id");
  return h;
}

// n float64 the reader has no use for (poses, quaternions, covariances).
void SkipF64(CdrReader& in, size_t n, const char* what) {
  for (size_t i = 0; i < n; ++i) in.F64(what);
}

std::array<double, 3> Vector3(CdrReader& in, const char* what) {
  std::array<double, 3> v{};
  in.F64s(v.data(), 3, what);
  return v;
}

// geometry_msgs/Twist: linear then angular Vector3; returns linear.x.
double TwistLinearX(CdrReader& in) {
  const std::array<double, 3> linear = Vector3(in, "twist.linear");
  Vector3(in, "twist.angular");
  return linear[0];
}

}  // namespace

ImuMsg DecodeImu(CdrReader& in) {
  ImuMsg m;
  m.header = DecodeHeader(in);
  SkipF64(in, 4, "orientation");
  SkipF64(in, 9, "orientation_covariance");
  m.angular_velocity = Vector3(in, "angular_velocity");
  SkipF64(in, 9, "angular_velocity_covariance");
  m.linear_acceleration = Vector3(in, "linear_acceleration");
  SkipF64(in, 9, "linear_acceleration_covariance");
  return m;
}

NavSatFixMsg DecodeNavSatFix(CdrReader& in) {
  NavSatFixMsg m;
  m.header = DecodeHeader(in);
  m.status = in.I8("status.status");
  in.U16("status.service");
  m.latitude = in.F64("latitude");
  m.longitude = in.F64("longitude");
  m.altitude = in.F64("altitude");
  in.F64s(m.position_covariance.data(), 9, "position_covariance");
  m.position_covariance_type = in.U8("position_covariance_type");
  return m;
}

SpeedMsg DecodeSpeed(CdrReader& in, const std::string& type) {
  SpeedMsg m;
  m.header = DecodeHeader(in);
  if (type == kOdometryType) {
    in.String("child_frame_id");
    SkipF64(in, 3 + 4, "pose.pose");
    SkipF64(in, 36, "pose.covariance");
    m.linear_x = TwistLinearX(in);
    SkipF64(in, 36, "twist.covariance");
  } else if (type == kTwistCovType) {
    m.linear_x = TwistLinearX(in);
    SkipF64(in, 36, "twist.covariance");
  } else {
    m.linear_x = TwistLinearX(in);
  }
  return m;
}

Header DecodeCloud(CdrReader& in, sensor_msgs::PointCloud2& out) {
  const Header h = DecodeHeader(in);
  out.height = in.U32("height");
  out.width = in.U32("width");
  // A PointField is at least 13 bytes: name length, offset, datatype, count.
  const uint32_t n_fields = in.SequenceLength(13, "fields");
  out.fields.resize(n_fields);
  for (sensor_msgs::PointField& f : out.fields) {
    f.name = in.String("fields.name");
    f.offset = in.U32("fields.offset");
    f.datatype = in.U8("fields.datatype");
    f.count = in.U32("fields.count");
  }
  out.is_bigendian = in.Bool("is_bigendian");
  out.point_step = in.U32("point_step");
  out.row_step = in.U32("row_step");
  const uint32_t n_bytes = in.SequenceLength(1, "data");
  const uint8_t* bytes = in.Bytes(n_bytes, "data");
  out.data.resize(n_bytes);
  if (n_bytes > 0) std::memcpy(out.data.data(), bytes, n_bytes);
  out.is_dense = in.Bool("is_dense");
  return h;
}

}  // namespace fusemap::rosbag2_detail
