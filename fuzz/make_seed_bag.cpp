// Writes the small ROS1 bags of the fuzz seed corpus into the folder given as the argument:
// /imu (sensor_msgs/Imu), /odom (nav_msgs/Odometry, or geometry_msgs/TwistStamped in the twist
// bag), /fix (sensor_msgs/NavSatFix) and /points (sensor_msgs/PointCloud2 with x y z intensity
// ring time), uncompressed, lz4 and bz2; and three one-cloud bags whose cloud has a value the
// reader must refuse (a ring beyond uint16, a NaN intensity, a point time of 1e30 s).
#include <rosbag/bag.h>

#include <cmath>
#include <cstdio>
#include <string>

#include "ros1_messages.h"

namespace {

using fusemap::test::Header;

// n points with x y z intensity ring time; point k at (1 + k, -2k, 0.5), ring k, time 0.01 k s.
sensor_msgs::PointCloud2 Cloud(double t, int n) {
  sensor_msgs::PointCloud2 c = fusemap::test::Cloud(
      Header(t, "lidar"), fusemap::test::RingTimeFields(), 24, static_cast<uint32_t>(n));
  for (int k = 0; k < n; ++k) {
    const float v[4] = {1.0f + k, -2.0f * k, 0.5f, 10.0f};
    const auto i = static_cast<uint32_t>(k);
    fusemap::test::Put(c, i, 0, v);
    fusemap::test::Put(c, i, 16, static_cast<uint16_t>(k));
    fusemap::test::Put(c, i, 20, 0.01f * k);
  }
  return c;
}

void Write(const std::string& path, rosbag::compression::CompressionType compression, bool twist) {
  rosbag::Bag bag(path, rosbag::bagmode::Write);
  bag.setCompression(compression);
  for (int k = 0; k < 4; ++k) {
    const double t = 100.0 + 0.1 * k;
    const ros::Time at(t + 0.001);
    bag.write("/imu", at, fusemap::test::Imu(Header(t, "imu"), 9.81, 0.01 * k));
    if (twist) {
      bag.write("/odom", at, fusemap::test::Twist(Header(t, "base"), 1.5));
    } else {
      bag.write("/odom", at, fusemap::test::Odometry(Header(t, "odom"), 1.5));
    }
    if (k % 2 == 0) {
      bag.write(
          "/fix", at,
          fusemap::test::Fix(Header(t, "gps"), 49.0, 8.4, 110.0, {1, 0, 0, 0, 1, 0, 0, 0, 4}));
      bag.write("/points", at, Cloud(t, 3));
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
      fusemap::test::Put(c, 1, f.offset, static_cast<float>(value));
    } else {  // FLOAT64 at offset 16: ring and time swap places with the 8 bytes there
      f.offset = 16;
      fusemap::test::Put(c, 1, 16, value);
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
