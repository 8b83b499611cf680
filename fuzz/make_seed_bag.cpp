// Writes the small ROS1 bags of the fuzz seed corpus into the folder given as the argument:
// /imu (sensor_msgs/Imu), /odom (nav_msgs/Odometry, or geometry_msgs/TwistStamped in the twist
// bag), /fix (sensor_msgs/NavSatFix) and /points (sensor_msgs/PointCloud2 with x y z intensity
// ring time), uncompressed, lz4 and bz2; and three one-cloud bags whose cloud has a value the
// reader must refuse (a ring beyond uint16, a NaN intensity, a point time of 1e30 s).
#include <geometry_msgs/TwistStamped.h>
#include <nav_msgs/Odometry.h>
#include <rosbag/bag.h>
#include <sensor_msgs/Imu.h>
#include <sensor_msgs/NavSatFix.h>
#include <sensor_msgs/PointCloud2.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <string>

namespace {

std_msgs::Header Header(double t, const char* frame) {
  std_msgs::Header h;
  h.stamp = ros::Time(t);
  h.frame_id = frame;
  return h;
}

sensor_msgs::PointCloud2 Cloud(double t, int n) {
  sensor_msgs::PointCloud2 c;
  c.header = Header(t, "lidar");
  c.height = 1;
  c.width = static_cast<uint32_t>(n);
  const char* names[] = {"x", "y", "z", "intensity", "ring", "time"};
  const uint8_t types[] = {sensor_msgs::PointField::FLOAT32, sensor_msgs::PointField::FLOAT32,
                           sensor_msgs::PointField::FLOAT32, sensor_msgs::PointField::FLOAT32,
                           sensor_msgs::PointField::UINT16,  sensor_msgs::PointField::FLOAT32};
  const uint32_t offsets[] = {0, 4, 8, 12, 16, 20};
  for (int i = 0; i < 6; ++i) {
    sensor_msgs::PointField f;
    f.name = names[i];
    f.offset = offsets[i];
    f.datatype = types[i];
    f.count = 1;
    c.fields.push_back(f);
  }
  c.point_step = 24;
  c.row_step = c.point_step * c.width;
  c.data.resize(c.row_step);
  for (int k = 0; k < n; ++k) {
    const float v[4] = {1.0f + k, -2.0f * k, 0.5f, 10.0f};
    const uint16_t ring = static_cast<uint16_t>(k);
    const float dt = 0.01f * k;
    std::memcpy(&c.data[24 * k], v, 16);
    std::memcpy(&c.data[24 * k + 16], &ring, 2);
    std::memcpy(&c.data[24 * k + 20], &dt, 4);
  }
  return c;
}

void Write(const std::string& path, rosbag::compression::CompressionType compression, bool twist) {
  rosbag::Bag bag(path, rosbag::bagmode::Write);
  bag.setCompression(compression);
  for (int k = 0; k < 4; ++k) {
    const double t = 100.0 + 0.1 * k;
    sensor_msgs::Imu imu;
    imu.header = Header(t, "imu");
    imu.linear_acceleration.z = 9.81;
    imu.angular_velocity.z = 0.01 * k;
    bag.write("/imu", ros::Time(t + 0.001), imu);
    if (twist) {
      geometry_msgs::TwistStamped w;
      w.header = Header(t, "base");
      w.twist.linear.x = 1.5;
      bag.write("/odom", ros::Time(t + 0.001), w);
    } else {
      nav_msgs::Odometry o;
      o.header = Header(t, "odom");
      o.twist.twist.linear.x = 1.5;
      bag.write("/odom", ros::Time(t + 0.001), o);
    }
    if (k % 2 == 0) {
      sensor_msgs::NavSatFix f;
      f.header = Header(t, "gps");
      f.latitude = 49.0;
      f.longitude = 8.4;
      f.altitude = 110.0;
      f.position_covariance = {1, 0, 0, 0, 1, 0, 0, 0, 4};
      f.position_covariance_type = sensor_msgs::NavSatFix::COVARIANCE_TYPE_DIAGONAL_KNOWN;
      bag.write("/fix", ros::Time(t + 0.001), f);
      bag.write("/points", ros::Time(t + 0.001), Cloud(t, 3));
    }
  }
  bag.close();
}

}  // namespace

// One cloud of 3 points whose field `name` is re-typed to `datatype` and set to `value` in the
// middle point.
void WriteOddCloud(const std::string& path, const char* name, uint8_t datatype, double value) {
  sensor_msgs::PointCloud2 c = Cloud(100.0, 3);
  for (sensor_msgs::PointField& f : c.fields) {
    if (f.name != name) continue;
    f.datatype = datatype;
    if (datatype == sensor_msgs::PointField::FLOAT32) {
      const float v = static_cast<float>(value);
      std::memcpy(&c.data[24 + f.offset], &v, 4);
    } else {  // FLOAT64 at offset 16: ring and time swap places with the 8 bytes there
      f.offset = 16;
      std::memcpy(&c.data[24 + 16], &value, 8);
    }
  }
  if (datatype == sensor_msgs::PointField::FLOAT64) {
    for (sensor_msgs::PointField& f : c.fields) {
      if (f.name != name && f.offset >= 16) f.name = std::string("unused_") + f.name;
    }
  }
  rosbag::Bag bag(path, rosbag::bagmode::Write);
  bag.write("/points", ros::Time(100.001), c);
  bag.close();
}

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: %s OUTPUT_FOLDER\n", argv[0]);
    return 2;
  }
  const std::string dir = argv[1];
  Write(dir + "/odometry.bag", rosbag::compression::Uncompressed, false);
  Write(dir + "/twist.bag", rosbag::compression::Uncompressed, true);
  Write(dir + "/odometry_lz4.bag", rosbag::compression::LZ4, false);
  Write(dir + "/odometry_bz2.bag", rosbag::compression::BZ2, false);
  WriteOddCloud(dir + "/ring_beyond_uint16.bag", "ring", sensor_msgs::PointField::FLOAT32, 1e9);
  WriteOddCloud(dir + "/nan_intensity.bag", "intensity", sensor_msgs::PointField::FLOAT32, NAN);
  WriteOddCloud(dir + "/far_point_time.bag", "time", sensor_msgs::PointField::FLOAT64, 1e30);
  return 0;
}
