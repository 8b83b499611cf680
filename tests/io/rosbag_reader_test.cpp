// The ROS1 bag reader on bags written here with the same library (rosbag::Bag in write mode),
// on broken copies of them, and on the real Husky bag.
#include "fusemap/io/rosbag_reader.h"

#include <geometry_msgs/TwistStamped.h>
#include <gtest/gtest.h>
#include <nav_msgs/Odometry.h>
#include <rosbag/bag.h>
#include <rosbag/view.h>
#include <sensor_msgs/Imu.h>
#include <sensor_msgs/NavSatFix.h>
#include <sensor_msgs/PointCloud2.h>
#include <std_msgs/String.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <random>

#include "fusemap/core/conventions.h"
#include "fusemap/core/error.h"
#include "ros1_messages.h"
#include "test_support.h"

namespace fusemap {
namespace {

namespace fs = std::filesystem;

fs::path TempDir() {
  const fs::path d = fs::path(FUSEMAP_BINARY_DIR) / "tests" / "wheel" / "bags";
  fs::create_directories(d);
  return d;
}

ros::Time T(double s) { return ros::Time(s); }

using test::Header;

// x y z intensity (float32), ring (uint16), time (float32 s): the cloud both readers are tested on.
sensor_msgs::PointCloud2 Cloud(double stamp, int n) { return test::RingTimeCloud(stamp, n); }

// 2 s of IMU at 100 Hz, odometry at 10 Hz, twist at 10 Hz, fixes at 1 Hz, clouds at 2 Hz, and a
// std_msgs/String topic. Record time = header stamp + 5 ms.
fs::path WriteTestBag(const std::string& name, rosbag::compression::CompressionType compression =
                                                   rosbag::compression::Uncompressed) {
  const fs::path path = TempDir() / name;
  rosbag::Bag bag(path.string(), rosbag::bagmode::Write);
  bag.setCompression(compression);
  const double t0 = 1000.0;
  for (int k = 0; k <= 200; ++k) {
    const double t = t0 + 0.01 * k;
    sensor_msgs::Imu m;
    m.header = Header(t, "imu");
    m.angular_velocity.z = 0.1 * k;
    m.linear_acceleration.z = 9.81;
    bag.write("/imu", T(t + 0.005), m);
    if (k % 10 == 0) {
      nav_msgs::Odometry o;
      o.header = Header(t, "odom");
      o.twist.twist.linear.x = 1.0 + 0.01 * k;
      bag.write("/odom", T(t + 0.005), o);
      geometry_msgs::TwistStamped w;
      w.header = Header(t, "base");
      w.twist.linear.x = 2.0;
      bag.write("/twist", T(t + 0.005), w);
    }
    if (k % 100 == 0) {
      sensor_msgs::NavSatFix f;
      f.header = Header(t, "gps");
      f.status.status = k == 0 ? sensor_msgs::NavSatStatus::STATUS_FIX
                               : sensor_msgs::NavSatStatus::STATUS_GBAS_FIX;
      f.latitude = 42.0 + 1e-5 * k;
      f.longitude = -71.0;
      f.altitude = 7.0;
      f.position_covariance = {0.81, 0, 0, 0, 0.81, 0, 0, 0, 3.24};
      f.position_covariance_type = k == 100
                                       ? sensor_msgs::NavSatFix::COVARIANCE_TYPE_UNKNOWN
                                       : sensor_msgs::NavSatFix::COVARIANCE_TYPE_DIAGONAL_KNOWN;
      bag.write("/fix", T(t + 0.005), f);
    }
    if (k % 50 == 0) bag.write("/points", T(t + 0.005), Cloud(t, 20));
    if (k == 7) {
      std_msgs::String s;
      s.data = "hello";
      bag.write("/chatter", T(t), s);
    }
  }
  // One fix without a fix, with NaN position: skipped.
  sensor_msgs::NavSatFix nofix;
  nofix.header = Header(t0 + 0.5, "gps");
  nofix.status.status = sensor_msgs::NavSatStatus::STATUS_NO_FIX;
  nofix.latitude = NAN;
  bag.write("/fix", T(t0 + 0.505), nofix);
  bag.close();
  return path;
}

RosbagOptions AllTopics() {
  RosbagOptions o;
  o.topics = {"/imu", "/odom", "/fix", "/points"};
  return o;
}

TEST(RosbagReader, ReadsEveryMessageTypeIntoTheSensorLog) {
  for (auto compression :
       {rosbag::compression::Uncompressed, rosbag::compression::BZ2, rosbag::compression::LZ4}) {
    const fs::path bag = WriteTestBag("all_" + std::to_string(compression) + ".bag", compression);
    const SensorLog log = ReadRosbag(bag.string(), AllTopics());
    ASSERT_EQ(log.imu.size(), 201u);
    ASSERT_EQ(log.wheel.size(), 21u);
    ASSERT_EQ(log.gnss.size(), 3u);  // the NaN "no fix" is dropped
    ASSERT_EQ(log.scans.size(), 5u);
    EXPECT_EQ(log.imu[10].t_ns, SecToNs(1000.1));  // header stamps, not record times
    EXPECT_DOUBLE_EQ(log.imu[10].gyro.z(), 1.0);
    EXPECT_DOUBLE_EQ(log.imu[10].acc.z(), 9.81);
    EXPECT_DOUBLE_EQ(log.wheel[3].speed, 1.3);
    EXPECT_EQ(log.gnss[0].status, 1);  // STATUS_FIX (0) + 1
    EXPECT_EQ(log.gnss[2].status, 3);  // GBAS
    EXPECT_DOUBLE_EQ(log.gnss[0].cov_enu(2, 2), 3.24);
    EXPECT_DOUBLE_EQ(log.gnss[1].cov_enu(0, 0), 25.0);  // unknown covariance -> 5 m
    EXPECT_DOUBLE_EQ(log.gnss[2].lat_deg, 42.002);
    ASSERT_TRUE(log.loader);
    const LidarScan scan = log.LoadScan(2);
    EXPECT_EQ(scan.t_ns, SecToNs(1001.0));
    EXPECT_TRUE(scan.has_point_times);
    ASSERT_EQ(scan.points.size(), 19u);
    EXPECT_FLOAT_EQ(scan.points[3].x, 5.0f);
    EXPECT_FLOAT_EQ(scan.points[3].intensity, 14.0f);
    EXPECT_EQ(scan.points[3].ring, 4);
    EXPECT_NEAR(scan.points[0].dt_s, -0.05, 1e-7);
    EXPECT_NEAR(NsToSec(log.scans[2].t_start_ns - log.scans[2].t_ns), -0.05, 1e-6);
    EXPECT_NEAR(NsToSec(log.scans[2].t_end_ns - log.scans[2].t_ns), 0.05, 1e-6);
    const auto events = log.Events();
    EXPECT_EQ(events.size(), 201u + 21u + 3u + 5u);
  }
}

TEST(RosbagReader, TwistStampedAndRecordStamps) {
  const fs::path bag = WriteTestBag("twist.bag");
  RosbagOptions o;
  o.topics.wheel = "/twist";
  o.stamp = BagStamp::kRecord;
  const SensorLog log = ReadRosbag(bag.string(), o);
  ASSERT_EQ(log.wheel.size(), 21u);
  EXPECT_DOUBLE_EQ(log.wheel[0].speed, 2.0);
  EXPECT_EQ(log.wheel[0].t_ns, SecToNs(1000.005));
  EXPECT_TRUE(log.imu.empty());
}

TEST(RosbagInfo, ListsTopicsTypesCountsAndRates) {
  const fs::path bag = WriteTestBag("info.bag");
  const BagInfo info = ReadBagInfo(bag.string());
  ASSERT_EQ(info.topics.size(), 6u);
  EXPECT_EQ(info.messages, 201u + 21u + 21u + 4u + 5u + 1u);
  EXPECT_EQ(info.topics[0].topic, "/chatter");
  EXPECT_EQ(info.topics[0].type, "std_msgs/String");
  EXPECT_EQ(info.topics[2].topic, "/imu");
  EXPECT_EQ(info.topics[2].count, 201u);
  EXPECT_NEAR(info.topics[2].rate_hz, 100.0, 1e-6);
  EXPECT_EQ(info.topics[0].rate_hz, 0.0);
}

// ---- bad input ----------------------------------------------------------------------------

template <typename F>
std::string InputErrorOf(F&& f) {
  try {
    f();
  } catch (const InputError& e) {
    return e.what();
  }
  ADD_FAILURE() << "no InputError";
  return {};
}

TEST(RosbagBadInput, MissingTopicListsTheTopicsTheBagHas) {
  const fs::path bag = WriteTestBag("missing.bag");
  RosbagOptions o = AllTopics();
  o.topics.imu = "/imu/data";
  const std::string msg = InputErrorOf([&] { ReadRosbag(bag.string(), o); });
  EXPECT_NE(msg.find("/imu/data"), std::string::npos) << msg;
  EXPECT_NE(msg.find("/imu (sensor_msgs/Imu)"), std::string::npos) << msg;
  EXPECT_NE(msg.find("/chatter (std_msgs/String)"), std::string::npos) << msg;
  EXPECT_NE(msg.find(bag.string()), std::string::npos) << msg;
}

TEST(RosbagBadInput, UnsupportedMessageTypeOnAConfiguredTopic) {
  const fs::path bag = WriteTestBag("types.bag");
  RosbagOptions o;
  o.topics.lidar = "/chatter";
  std::string msg = InputErrorOf([&] { ReadRosbag(bag.string(), o); });
  EXPECT_NE(msg.find("std_msgs/String"), std::string::npos) << msg;
  EXPECT_NE(msg.find("sensor_msgs/PointCloud2"), std::string::npos) << msg;
  o.topics = {};
  o.topics.imu = "/odom";
  msg = InputErrorOf([&] { ReadRosbag(bag.string(), o); });
  EXPECT_NE(msg.find("nav_msgs/Odometry"), std::string::npos) << msg;
  EXPECT_THROW(ReadRosbag(bag.string(), RosbagOptions{}), ConfigError);
}

TEST(RosbagBadInput, ZeroHeaderStampAndNonFiniteValues) {
  const fs::path path = TempDir() / "stamps.bag";
  {
    rosbag::Bag bag(path.string(), rosbag::bagmode::Write);
    sensor_msgs::Imu m;
    bag.write("/imu", T(5.0), m);  // header stamp 0
    nav_msgs::Odometry o;
    o.header = Header(5.0, "odom");
    o.twist.twist.linear.x = NAN;
    bag.write("/odom", T(5.0), o);
  }
  RosbagOptions o;
  o.topics.imu = "/imu";
  EXPECT_NE(InputErrorOf([&] { ReadRosbag(path.string(), o); }).find("header stamp is zero"),
            std::string::npos);
  o.stamp = BagStamp::kRecord;
  EXPECT_EQ(ReadRosbag(path.string(), o).imu.size(), 1u);
  o.topics = {};
  o.topics.wheel = "/odom";
  EXPECT_NE(InputErrorOf([&] { ReadRosbag(path.string(), o); }).find("not finite"),
            std::string::npos);
}

TEST(RosbagBadInput, MalformedPointCloud) {
  const fs::path path = TempDir() / "cloud.bag";
  {
    rosbag::Bag bag(path.string(), rosbag::bagmode::Write);
    sensor_msgs::PointCloud2 c = Cloud(5.0, 10);
    c.data.resize(100);  // shorter than height * row_step
    bag.write("/points", T(5.0), c);
  }
  RosbagOptions o;
  o.topics.lidar = "/points";
  const std::string msg = InputErrorOf([&] { ReadRosbag(path.string(), o); });
  EXPECT_NE(msg.find("row_step"), std::string::npos) << msg;
}

std::string Slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}
void Spit(const fs::path& p, const std::string& bytes) {
  std::ofstream out(p, std::ios::binary | std::ios::trunc);
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
}

TEST(RosbagBadInput, MissingEmptyAndNotABag) {
  RosbagOptions o = AllTopics();
  EXPECT_NE(InputErrorOf([&] {
              ReadRosbag((TempDir() / "absent.bag").string(), o);
            }).find("no such bag file"),
            std::string::npos);
  Spit(TempDir() / "empty.bag", "");
  InputErrorOf([&] { ReadRosbag((TempDir() / "empty.bag").string(), o); });
  Spit(TempDir() / "text.bag", "this is not a bag\n");
  InputErrorOf([&] { ReadBagInfo((TempDir() / "text.bag").string()); });
}

// Every truncation of a small bag: either a clear InputError or (never) a crash; a cut before
// the index can never read as a complete bag.
TEST(RosbagBadInput, TruncatedBagsGiveAnInputError) {
  for (auto compression : {rosbag::compression::Uncompressed, rosbag::compression::BZ2}) {
    const fs::path good = WriteTestBag("trunc_src.bag", compression);
    const std::string bytes = Slurp(good);
    const fs::path cut = TempDir() / "truncated.bag";
    for (double frac : {0.001, 0.01, 0.1, 0.3, 0.5, 0.7, 0.9, 0.99, 0.999}) {
      Spit(cut, bytes.substr(0, static_cast<size_t>(frac * bytes.size())));
      const std::string msg = InputErrorOf([&] { ReadRosbag(cut.string(), AllTopics()); });
      EXPECT_NE(msg.find(cut.string()), std::string::npos) << msg;
      InputErrorOf([&] { ReadBagInfo(cut.string()); });
    }
  }
}

// Overwritten bytes in the chunks: a bz2 chunk fails its checksum; an uncompressed one may
// decode to other values or fail. Either way: an InputError or a log, never a crash or another
// exception type.
TEST(RosbagBadInput, CorruptChunksGiveAnInputErrorOrAValidLog) {
  std::mt19937 rng(99);
  for (auto compression : {rosbag::compression::BZ2, rosbag::compression::Uncompressed}) {
    const std::string bytes = Slurp(WriteTestBag("corrupt_src.bag", compression));
    const fs::path bad = TempDir() / "corrupt.bag";
    int errors = 0;
    for (int trial = 0; trial < 30; ++trial) {
      std::string b = bytes;
      const size_t at = 4096 + rng() % (b.size() / 2);
      for (size_t i = 0; i < 16 && at + i < b.size(); ++i) b[at + i] = static_cast<char>(rng());
      Spit(bad, b);
      try {
        const SensorLog log = ReadRosbag(bad.string(), AllTopics());
        for (size_t i = 0; i < log.scans.size(); ++i) log.LoadScan(i);
      } catch (const InputError&) {
        ++errors;
      }
    }
    // bz2: bytes in the chunks fail their checksum, bytes in the index fail the structure
    // check; bytes inside a message definition text (the connection records at the end) are
    // checked by no one and read fine. Uncompressed chunks carry no checksum: damaged values
    // inside messages read as other values (the format cannot tell), damaged structure fails.
    if (compression == rosbag::compression::BZ2) {
      EXPECT_GE(errors, 15);
    } else {
      EXPECT_GE(errors, 3);
    }
  }
}

// ---- the real Husky bag --------------------------------------------------------------------

constexpr const char* kHusky = "rosbag/husky_outdoor_imu_wheel_gps.bag";

TEST(RosbagHusky, TopicsCountsAndRates) {
  FUSEMAP_REQUIRE_DATA(kHusky);
  const BagInfo info = ReadBagInfo((test::DataDir() / kHusky).string());
  ASSERT_EQ(info.topics.size(), 3u);
  EXPECT_NEAR(NsToSec(info.t_end_ns - info.t_begin_ns), 395.3, 0.5);
  struct Want {
    const char* topic;
    const char* type;
    size_t count;
    double rate;
  };
  const Want want[] = {{"/fix", "sensor_msgs/NavSatFix", 989, 2.5},
                       {"/husky_velocity_controller/odom", "nav_msgs/Odometry", 3952, 10.0},
                       {"/imu/data", "sensor_msgs/Imu", 11865, 30.0}};
  for (int i = 0; i < 3; ++i) {
    EXPECT_EQ(info.topics[i].topic, want[i].topic);
    EXPECT_EQ(info.topics[i].type, want[i].type);
    EXPECT_EQ(info.topics[i].count, want[i].count);
    EXPECT_NEAR(info.topics[i].rate_hz, want[i].rate, 0.02 * want[i].rate);
  }
}

TEST(RosbagHusky, WheelDistanceGravityAndFixes) {
  FUSEMAP_REQUIRE_DATA(kHusky);
  RosbagOptions o;
  o.topics.imu = "/imu/data";
  o.topics.wheel = "/husky_velocity_controller/odom";
  o.topics.gnss = "/fix";
  const SensorLog log = ReadRosbag((test::DataDir() / kHusky).string(), o);
  ASSERT_EQ(log.imu.size(), 11865u);
  ASSERT_EQ(log.wheel.size(), 3952u);
  ASSERT_EQ(log.gnss.size(), 989u);
  EXPECT_TRUE(log.scans.empty());

  // The encoder distance: 358.9 m. (The "~396 m" of the data notes is the fix-to-fix path
  // length, inflated by the fixes' ~1 m noise; fixes 2 s apart give ~358 m, see below.)
  double distance = 0.0;
  for (size_t k = 1; k < log.wheel.size(); ++k) {
    const double dt = NsToSec(log.wheel[k].t_ns - log.wheel[k - 1].t_ns);
    EXPECT_GT(dt, 0.0);
    EXPECT_LT(dt, 0.25);
    distance += 0.5 * dt * (std::abs(log.wheel[k].speed) + std::abs(log.wheel[k - 1].speed));
  }
  EXPECT_NEAR(distance, 358.9, 1.0);

  // Fixes: local flat-earth ENU; path length over 2 s steps agrees with the encoder to 2%.
  const double lat0 = log.gnss[0].lat_deg * M_PI / 180.0;
  auto enu = [&](const GnssFix& f) {
    return Eigen::Vector2d(
        (f.lon_deg - log.gnss[0].lon_deg) * M_PI / 180.0 * 6378137.0 * std::cos(lat0),
        (f.lat_deg - log.gnss[0].lat_deg) * M_PI / 180.0 * 6378137.0);
  };
  double gnss_path = 0.0;
  for (size_t k = 5; k < log.gnss.size(); k += 5)
    gnss_path += (enu(log.gnss[k]) - enu(log.gnss[k - 5])).norm();
  EXPECT_NEAR(gnss_path / distance, 1.0, 0.02) << gnss_path;
  for (const GnssFix& f : log.gnss) {
    EXPECT_GE(f.status, 1);
    EXPECT_GT(f.cov_enu(0, 0), 0.0);
  }

  // Gravity: the accelerometer reads the specific force, +g along body-up; |a| ~ 9.8 on average.
  double mean_norm = 0.0;
  for (const ImuSample& s : log.imu) mean_norm += s.acc.norm();
  mean_norm /= static_cast<double>(log.imu.size());
  EXPECT_NEAR(mean_norm, 9.81, 0.1);
  // At the start (vehicle still, first 0.5 s) the reading points up, here along the IMU's +y.
  Eigen::Vector3d start = Eigen::Vector3d::Zero();
  for (int k = 0; k < 15; ++k) start += log.imu[k].acc / 15.0;
  EXPECT_GT(start.y(), 9.0) << start.transpose();
}

// The bag's own orientation estimate carries the specific force into the world: +9.8 along
// world up, the sign fusemap's conventions use (an accelerometer at rest reads +g upwards).
TEST(RosbagHusky, SpecificForceIsUpInTheWorldFrame) {
  FUSEMAP_REQUIRE_DATA(kHusky);
  rosbag::Bag bag((test::DataDir() / kHusky).string(), rosbag::bagmode::Read);
  rosbag::View view(bag, rosbag::TopicQuery("/imu/data"));
  Eigen::Vector3d up = Eigen::Vector3d::Zero();
  size_t n = 0;
  for (const rosbag::MessageInstance& m : view) {
    const auto imu = m.instantiate<sensor_msgs::Imu>();
    ASSERT_TRUE(imu);
    const Eigen::Quaterniond q(imu->orientation.w, imu->orientation.x, imu->orientation.y,
                               imu->orientation.z);
    up += q * Eigen::Vector3d(imu->linear_acceleration.x, imu->linear_acceleration.y,
                              imu->linear_acceleration.z);
    ++n;
  }
  up /= static_cast<double>(n);
  EXPECT_NEAR(up.z(), kGravity, 0.1) << up.transpose();
  EXPECT_LT(up.head<2>().norm(), 0.2) << up.transpose();
}

}  // namespace
}  // namespace fusemap
