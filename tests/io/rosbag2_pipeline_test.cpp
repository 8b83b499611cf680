// `fusemap run` on a ROS 2 bag: a short simulated drive written as a ROS 1 bag and as a ROS 2 bag
// folder (the same messages) maps to the same trajectory, byte for byte; and a folder holding
// only a .db3 fails with one error saying metadata.yaml is missing.
#include <gtest/gtest.h>
#include <rosbag/bag.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>

#include "fusemap/core/error.h"
#include "fusemap/io/rosbag2_reader.h"
#include "fusemap/pipeline/config.h"
#include "fusemap/pipeline/run.h"
#include "fusemap/sim/simulate.h"
#include "rosbag2_test_writer.h"
#include "sim_test_util.h"

namespace fusemap {
namespace {

namespace fs = std::filesystem;

// Unique per process (CTest runs each case in a process of its own); removed by each case.
fs::path ProcessDir() {
  return fs::temp_directory_path() / ("fusemap_rosbag2_pipeline_" + std::to_string(::getpid()));
}

fs::path TempDir(const std::string& name) {
  const fs::path d = ProcessDir() / name;
  fs::remove_all(d);
  fs::create_directories(d.parent_path());
  return d;
}

std_msgs::Header Header(int64_t t_ns, const char* frame) {
  std_msgs::Header h;
  h.stamp.fromNSec(static_cast<uint64_t>(t_ns));
  h.frame_id = frame;
  return h;
}

// x y z intensity dt (float32) and ring (uint16); dt is the point's time after the stamp [s].
sensor_msgs::PointCloud2 ToCloud(const LidarScan& scan) {
  sensor_msgs::PointCloud2 c;
  c.header = Header(scan.t_ns, "lidar");
  c.height = 1;
  c.width = static_cast<uint32_t>(scan.points.size());
  const char* names[] = {"x", "y", "z", "intensity", "time", "ring"};
  for (uint32_t i = 0; i < 6; ++i) {
    sensor_msgs::PointField f;
    f.name = names[i];
    f.offset = 4 * i;
    f.datatype = i < 5 ? sensor_msgs::PointField::FLOAT32 : sensor_msgs::PointField::UINT16;
    f.count = 1;
    c.fields.push_back(f);
  }
  c.point_step = 24;
  c.row_step = c.point_step * c.width;
  c.data.assign(c.row_step, 0);
  for (size_t k = 0; k < scan.points.size(); ++k) {
    const LidarPoint& p = scan.points[k];
    const float v[5] = {p.x, p.y, p.z, p.intensity, p.dt_s};
    std::memcpy(&c.data[24 * k], v, sizeof v);
    std::memcpy(&c.data[24 * k + 20], &p.ring, 2);
  }
  return c;
}

struct Bags {
  fs::path ros1, ros2;
};

// The simulated IMU, wheel speed (nav_msgs/Odometry), fixes and sweeps on the default topics,
// each message recorded at its header stamp.
Bags WriteSimulatedBags(const sim::SimResult& sim) {
  const Bags out{TempDir("drive.bag"), TempDir("drive_ros2")};
  rosbag::Bag bag1(out.ros1.string(), rosbag::bagmode::Write);
  test::Rosbag2Writer bag2(out.ros2);
  auto write = [&](const std::string& topic, const std::string& type2, int64_t t_ns,
                   const auto& msg) {
    bag1.write(topic, ros::Time().fromNSec(static_cast<uint64_t>(t_ns)), msg);
    bag2.Write(topic, type2, t_ns, test::ToCdr(msg));
  };
  for (const ImuSample& s : sim.imu) {
    sensor_msgs::Imu m;
    m.header = Header(s.t_ns, "imu");
    m.orientation.w = 1.0;
    m.angular_velocity.x = s.gyro.x();
    m.angular_velocity.y = s.gyro.y();
    m.angular_velocity.z = s.gyro.z();
    m.linear_acceleration.x = s.acc.x();
    m.linear_acceleration.y = s.acc.y();
    m.linear_acceleration.z = s.acc.z();
    write("/imu/data", "sensor_msgs/msg/Imu", s.t_ns, m);
  }
  for (const WheelSpeed& w : sim.wheel) {
    nav_msgs::Odometry m;
    m.header = Header(w.t_ns, "odom");
    m.twist.twist.linear.x = w.speed;
    write("/odom", "nav_msgs/msg/Odometry", w.t_ns, m);
  }
  for (const sim::SimGnssFix& g : sim.gnss) {
    sensor_msgs::NavSatFix m;
    m.header = Header(g.fix.t_ns, "gps");
    m.status.status = static_cast<int8_t>(g.fix.status - 1);
    m.latitude = g.fix.lat_deg;
    m.longitude = g.fix.lon_deg;
    m.altitude = g.fix.alt_m;
    for (int i = 0; i < 9; ++i) m.position_covariance[i] = g.fix.cov_enu(i / 3, i % 3);
    m.position_covariance_type = sensor_msgs::NavSatFix::COVARIANCE_TYPE_DIAGONAL_KNOWN;
    write("/fix", "sensor_msgs/msg/NavSatFix", g.fix.t_ns, m);
  }
  for (size_t k = 0; k < sim.sweeps.size(); ++k) {
    const LidarScan scan = sim.Sweep(k).scan;
    write("/points", "sensor_msgs/msg/PointCloud2", scan.t_ns, ToCloud(scan));
  }
  bag1.close();
  bag2.Close();
  return out;
}

std::string Slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

TEST(Rosbag2Pipeline, SameTrajectoryAsTheRos1BagOfTheSameMessages) {
  sim::SimConfig sc = sim::test::ShortDrive(11, 50.0);
  sc.city.stationary_start_s = 1.0;
  const sim::SimResult sim = sim::SimulateDrive(sc);
  const Bags bags = WriteSimulatedBags(sim);

  pipeline::PipelineConfig c;          // the default topics: /imu/data /points /fix /odom
  c.extrinsics.override_T_b_l = true;  // bags carry no calibration
  c.extrinsics.t_b_l = sc.lidar.t_b_l;
  c.extrinsics.rpy_b_l_deg = sc.lidar.rpy_b_l_deg;
  const fs::path out1 = TempDir("out_ros1"), out2 = TempDir("out_ros2");
  const pipeline::RunResult r1 = pipeline::RunPipeline(c, bags.ros1.string(), out1.string());
  const pipeline::RunResult r2 = pipeline::RunPipeline(c, bags.ros2.string(), out2.string());
  EXPECT_GT(r1.keyframes, 5);
  EXPECT_EQ(r2.keyframes, r1.keyframes);
  EXPECT_EQ(r2.map_points, r1.map_points);
  for (const char* f : {"keyframes.tum", "odometry.tum", "graph.g2o"}) {
    const std::string a = Slurp(out1 / f), b = Slurp(out2 / f);
    EXPECT_FALSE(a.empty()) << f;
    EXPECT_TRUE(a == b) << f << " differs between the ROS 1 and the ROS 2 bag";
  }
  fs::remove_all(ProcessDir());
}

TEST(Rosbag2Pipeline, AFolderWithOnlyADb3SaysMetadataYamlIsMissing) {
  const fs::path bag = TempDir("only_db3");
  {
    test::Rosbag2Writer w(bag);
    sensor_msgs::Imu m;
    m.header = Header(1000000000, "imu");
    w.Write("/imu/data", "sensor_msgs/msg/Imu", 1000000000, test::ToCdr(m));
  }
  fs::remove(bag / "metadata.yaml");
  try {
    pipeline::RunPipeline(pipeline::PipelineConfig{}, bag.string(), TempDir("out_db3").string());
    ADD_FAILURE() << "no InputError";
  } catch (const InputError& e) {
    EXPECT_EQ(e.file(), (bag / "metadata.yaml").string());
    EXPECT_NE(std::string(e.what()).find("metadata.yaml is missing"), std::string::npos)
        << e.what();
  }
  fs::remove_all(ProcessDir());
}

}  // namespace
}  // namespace fusemap
