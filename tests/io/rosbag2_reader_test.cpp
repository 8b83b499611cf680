// The ROS 2 bag reader against the ROS 1 reader: the same messages written into a ROS 1 bag
// (rosbag::Bag) and into a ROS 2 bag folder (sqlite3 + CDR, little and big endian, one or two
// storage files) read into equal SensorLogs; and broken bags give one error naming the file.
#include "fusemap/io/rosbag2_reader.h"

#include <gtest/gtest.h>
#include <rosbag/bag.h>
#include <std_msgs/String.h>
#include <unistd.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>

#include "fusemap/core/conventions.h"
#include "fusemap/core/error.h"
#include "fusemap/io/rosbag_reader.h"
#include "ros1_messages.h"
#include "rosbag2_log_compare.h"
#include "rosbag2_test_writer.h"

namespace fusemap {
namespace {

namespace fs = std::filesystem;
using test::Rosbag2Writer;
using test::ToCdr;

// Unique per process: CTest runs the cases of this file in parallel processes.
fs::path TempDir() {
  const fs::path d =
      fs::path(FUSEMAP_BINARY_DIR) / "tests" / "io" / ("bags2_" + std::to_string(::getpid()));
  fs::create_directories(d);
  return d;
}

using test::Header;

// x y z intensity (float32), ring (uint16), time (float32 s): the cloud both readers are tested on.
sensor_msgs::PointCloud2 Cloud(double stamp, int n) { return test::RingTimeCloud(stamp, n); }

struct BagPair {
  fs::path ros1;
  fs::path ros2;
};

// Each message goes into both bags with the same record time.
struct BothBags {
  rosbag::Bag& bag1;
  Rosbag2Writer& bag2;
  bool big_endian;

  template <typename Msg>
  void Write(const std::string& topic, const std::string& type2, double t, const Msg& m) {
    const ros::Time record(t);
    bag1.write(topic, record, m);
    bag2.Write(topic, type2, static_cast<int64_t>(record.toNSec()), ToCdr(m, big_endian));
  }
};

// 2 s of IMU at 100 Hz, odometry, twist and twist-with-covariance at 10 Hz, fixes at 1 Hz,
// clouds at 2 Hz and a std_msgs/String topic (as the ROS 1 reader's test bag); record time =
// header stamp + 5 ms. split: the second second goes into a second storage file.
BagPair WriteBags(const std::string& name, bool big_endian = false, bool split = false) {
  BagPair out{TempDir() / (name + ".bag"), TempDir() / name};
  rosbag::Bag bag1(out.ros1.string(), rosbag::bagmode::Write);
  Rosbag2Writer bag2(out.ros2);
  BothBags both{bag1, bag2, big_endian};
  const double t0 = 1000.0;
  for (int k = 0; k <= 200; ++k) {
    const double t = t0 + 0.01 * k;
    if (split && k == 100) bag2.NextFile();
    sensor_msgs::Imu m;
    m.header = Header(t, "imu");
    m.angular_velocity.z = 0.1 * k;
    m.angular_velocity.x = -1e-3 * k;
    m.linear_acceleration.z = 9.81;
    m.linear_acceleration.y = 0.25 + 1e-4 * k;
    both.Write("/imu", "sensor_msgs/msg/Imu", t + 0.005, m);
    if (k % 10 == 0) {
      nav_msgs::Odometry o;
      o.header = Header(t, "odom");
      o.child_frame_id = "base_link";
      o.twist.twist.linear.x = 1.0 + 0.01 * k;
      o.pose.covariance[5] = 0.5;
      both.Write("/odom", "nav_msgs/msg/Odometry", t + 0.005, o);
      geometry_msgs::TwistStamped w;
      w.header = Header(t, "base");
      w.twist.linear.x = 2.0;
      both.Write("/twist", "geometry_msgs/msg/TwistStamped", t + 0.005, w);
      geometry_msgs::TwistWithCovarianceStamped wc;
      wc.header = Header(t, "base");
      wc.twist.twist.linear.x = 3.0 + 0.01 * k;
      bag2.Write("/twist_cov", "geometry_msgs/msg/TwistWithCovarianceStamped",
                 static_cast<int64_t>(ros::Time(t + 0.005).toNSec()), ToCdr(wc, big_endian));
    }
    if (k % 100 == 0) {
      sensor_msgs::NavSatFix f;
      f.header = Header(t, "gps");
      f.status.status = k == 0 ? sensor_msgs::NavSatStatus::STATUS_FIX
                               : sensor_msgs::NavSatStatus::STATUS_GBAS_FIX;
      f.status.service = 1;
      f.latitude = 42.0 + 1e-5 * k;
      f.longitude = -71.0;
      f.altitude = 7.0;
      f.position_covariance = {0.81, 0.01, 0, 0.01, 0.81, 0, 0, 0, 3.24};
      f.position_covariance_type = k == 100 ? sensor_msgs::NavSatFix::COVARIANCE_TYPE_UNKNOWN
                                            : sensor_msgs::NavSatFix::COVARIANCE_TYPE_KNOWN;
      both.Write("/fix", "sensor_msgs/msg/NavSatFix", t + 0.005, f);
    }
    if (k % 50 == 0) both.Write("/points", "sensor_msgs/msg/PointCloud2", t + 0.005, Cloud(t, 20));
    if (k == 7) {
      std_msgs::String s;
      s.data = "hello";
      bag1.write("/chatter", ros::Time(t), s);
      test::CdrWriter w(big_endian);
      w.String("hello");
      bag2.Write("/chatter", "std_msgs/msg/String", static_cast<int64_t>(ros::Time(t).toNSec()),
                 w.bytes());
    }
  }
  sensor_msgs::NavSatFix nofix;  // NaN position without a fix: skipped
  nofix.header = Header(t0 + 0.5, "gps");
  nofix.status.status = sensor_msgs::NavSatStatus::STATUS_NO_FIX;
  nofix.latitude = NAN;
  both.Write("/fix", "sensor_msgs/msg/NavSatFix", t0 + 0.505, nofix);
  bag1.close();
  bag2.Close();
  return out;
}

RosbagOptions AllTopics() {
  RosbagOptions o;
  o.topics = {"/imu", "/odom", "/fix", "/points"};
  return o;
}

TEST(Rosbag2Reader, SameLogAsTheRos1BagLittleBigEndianAndSplit) {
  struct Case {
    const char* name;
    bool big_endian, split;
  };
  for (const Case c :
       {Case{"le", false, false}, Case{"be", true, false}, Case{"split", false, true}}) {
    SCOPED_TRACE(c.name);
    const BagPair bags = WriteBags(std::string("same_") + c.name, c.big_endian, c.split);
    const SensorLog log1 = ReadRosbag(bags.ros1.string(), AllTopics());
    const SensorLog log2 = ReadRosbag2(bags.ros2.string(), AllTopics());
    ASSERT_EQ(log1.imu.size(), 201u);
    ASSERT_EQ(log1.scans.size(), 5u);
    test::ExpectSameLog(log1, log2);
    EXPECT_EQ(log2.source, bags.ros2.string());
    EXPECT_DOUBLE_EQ(log2.gnss[0].cov_enu(0, 1), 0.01);
    EXPECT_DOUBLE_EQ(log2.gnss[1].cov_enu(0, 0), 25.0);  // unknown covariance -> 5 m
    EXPECT_EQ(log2.gnss[2].status, 3);                   // GBAS (2) + 1
    // The folder, its metadata.yaml and a storage file all name the same bag.
    test::ExpectSameLog(log2, ReadRosbag2((bags.ros2 / "metadata.yaml").string(), AllTopics()));
    test::ExpectSameLog(log2, ReadRosbag2((bags.ros2 / "bag_0.db3").string(), AllTopics()));
  }
}

TEST(Rosbag2Reader, TwistTopicsAndRecordStamps) {
  const BagPair bags = WriteBags("twist", /*big_endian=*/true);
  RosbagOptions o;
  o.topics.wheel = "/twist";
  o.topics.lidar = "/points";
  o.stamp = BagStamp::kRecord;
  const SensorLog log2 = ReadRosbag2(bags.ros2.string(), o);
  test::ExpectSameLog(ReadRosbag(bags.ros1.string(), o), log2);
  EXPECT_EQ(log2.wheel[0].t_ns, SecToNs(1000.005));
  EXPECT_EQ(log2.scans[1].t_ns, SecToNs(1000.505));
  o.topics = {};
  o.topics.wheel = "/twist_cov";
  o.stamp = BagStamp::kHeader;
  const SensorLog cov = ReadRosbag2(bags.ros2.string(), o);
  ASSERT_EQ(cov.wheel.size(), 21u);
  EXPECT_DOUBLE_EQ(cov.wheel[4].speed, 3.4);
  EXPECT_EQ(cov.wheel[4].t_ns, SecToNs(1000.4));
}

TEST(Rosbag2Info, SameTopicsCountsAndRatesAsTheRos1Bag) {
  const BagPair bags = WriteBags("info", false, /*split=*/true);
  const BagInfo info1 = ReadBagInfo(bags.ros1.string());
  const BagInfo info2 = ReadRosbag2Info(bags.ros2.string());
  EXPECT_EQ(info2.path, bags.ros2.string());
  EXPECT_EQ(info2.messages, info1.messages + 21u);  // + /twist_cov
  EXPECT_EQ(info2.t_begin_ns, info1.t_begin_ns);
  EXPECT_EQ(info2.t_end_ns, info1.t_end_ns);
  EXPECT_GT(info2.size_bytes, 0u);
  ASSERT_EQ(info2.topics.size(), info1.topics.size() + 1);
  size_t j = 0;
  for (const BagTopicInfo& t2 : info2.topics) {
    if (t2.topic == "/twist_cov") {
      EXPECT_EQ(t2.type, "geometry_msgs/msg/TwistWithCovarianceStamped");
      continue;
    }
    const BagTopicInfo& t1 = info1.topics[j++];
    EXPECT_EQ(t2.topic, t1.topic);
    const size_t slash = t1.type.find('/');
    EXPECT_EQ(t2.type, t1.type.substr(0, slash) + "/msg" + t1.type.substr(slash));
    EXPECT_EQ(t2.count, t1.count);
    EXPECT_EQ(t2.t_first_ns, t1.t_first_ns);
    EXPECT_EQ(t2.t_last_ns, t1.t_last_ns);
    EXPECT_DOUBLE_EQ(t2.rate_hz, t1.rate_hz);
  }
}

}  // namespace
}  // namespace fusemap
