// ROS 1 bags as drivers and users write them: topics chosen by message type, the per-point time
// fields of Velodyne, Ouster, Hesai and Livox clouds (or none), and the lidar extrinsic from
// /tf_static. Bags are written here with rosbag::Bag in write mode.
#include <gtest/gtest.h>
#include <rosbag/bag.h>
#include <sensor_msgs/Imu.h>
#include <sensor_msgs/PointCloud2.h>

#include <cstring>
#include <filesystem>

#include "fusemap/core/conventions.h"
#include "fusemap/core/error.h"
#include "fusemap/io/rosbag_reader.h"
#include "fusemap/io/topic_select.h"
#include "ros1_messages.h"
#include "rosbag_tf.h"

namespace fusemap {
namespace {

namespace fs = std::filesystem;
using sensor_msgs::PointField;

fs::path TempDir() {
  const fs::path d = fs::path(FUSEMAP_BINARY_DIR) / "tests" / "io" / "bags";
  fs::create_directories(d);
  return d;
}

BagTopicInfo Topic(const std::string& name, const std::string& type, size_t count = 10) {
  BagTopicInfo t;
  t.topic = name;
  t.type = type;
  t.count = count;
  return t;
}

bool Contains(const std::vector<std::string>& notes, const std::string& part) {
  for (const std::string& n : notes) {
    if (n.find(part) != std::string::npos) return true;
  }
  return false;
}

// ---- topic selection ------------------------------------------------------------------------

TEST(SelectBagTopics, TheOnlyTopicOfEachTypeIsChosen) {
  const std::vector<BagTopicInfo> topics = {
      Topic("/points", "sensor_msgs/PointCloud2"), Topic("/imu/data", "sensor_msgs/Imu"),
      Topic("/husky/odom", "nav_msgs/Odometry"), Topic("/chatter", "std_msgs/String")};
  std::vector<std::string> notes;
  const RosbagTopics t = SelectBagTopics(topics, {}, "x.bag", &notes);
  EXPECT_EQ(t.imu, "/imu/data");
  EXPECT_EQ(t.lidar, "/points");
  EXPECT_EQ(t.wheel, "/husky/odom");
  EXPECT_EQ(t.gnss, "");
  EXPECT_TRUE(Contains(notes, "imu: /imu/data")) << notes.front();
  // The absent optional sensor is a note, not an error.
  EXPECT_TRUE(Contains(notes, "no gnss topic (sensor_msgs/NavSatFix)"));
}

TEST(SelectBagTopics, Ros2TypeNamesAndTopicsWithoutMessages) {
  const std::vector<BagTopicInfo> topics = {Topic("/imu", "sensor_msgs/msg/Imu"),
                                            Topic("/imu_empty", "sensor_msgs/msg/Imu", 0),
                                            Topic("/twist", "geometry_msgs/msg/TwistStamped")};
  const RosbagTopics t = SelectBagTopics(topics, {}, "x", nullptr);
  EXPECT_EQ(t.imu, "/imu");
  EXPECT_EQ(t.wheel, "/twist");
}

TEST(SelectBagTopics, TwoTopicsOfATypeNameBothAndTheKey) {
  const std::vector<BagTopicInfo> topics = {
      Topic("/imu/data", "sensor_msgs/Imu"), Topic("/imu/raw", "sensor_msgs/Imu"),
      Topic("/odom", "nav_msgs/Odometry"), Topic("/cmd", "geometry_msgs/TwistStamped")};
  try {
    SelectBagTopics(topics, {}, "two.bag", nullptr);
    FAIL() << "no InputError";
  } catch (const InputError& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("/imu/data"), std::string::npos) << m;
    EXPECT_NE(m.find("/imu/raw"), std::string::npos) << m;
    EXPECT_NE(m.find("input.topic_imu"), std::string::npos) << m;
    EXPECT_NE(m.find("two.bag"), std::string::npos) << m;
  }
  // Naming the IMU leaves the two wheel candidates (odometry and twist) ambiguous.
  RosbagTopics configured;
  configured.imu = "/imu/raw";
  try {
    SelectBagTopics(topics, configured, "two.bag", nullptr);
    FAIL() << "no InputError";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("input.topic_wheel"), std::string::npos) << e.what();
  }
  configured.wheel = "/odom";
  const RosbagTopics t = SelectBagTopics(topics, configured, "two.bag", nullptr);
  EXPECT_EQ(t.imu, "/imu/raw");
  EXPECT_EQ(t.wheel, "/odom");
}

TEST(SelectBagTopics, ConfiguredNamesAreChecked) {
  const std::vector<BagTopicInfo> topics = {Topic("/imu", "sensor_msgs/Imu")};
  RosbagTopics configured;
  configured.imu = "/imu/data";
  EXPECT_THROW(SelectBagTopics(topics, configured, "x", nullptr), InputError);
  configured.imu = "";
  configured.lidar = "/imu";  // wrong type
  EXPECT_THROW(SelectBagTopics(topics, configured, "x", nullptr), InputError);
  // Nothing fusemap reads at all.
  EXPECT_THROW(SelectBagTopics({Topic("/chatter", "std_msgs/String")}, {}, "x", nullptr),
               InputError);
}

// ---- point clouds as drivers write them -----------------------------------------------------

using Driver = test::LidarDriver;
constexpr int kPoints = 11;
constexpr double kStamp = 1000.0;
constexpr double kSweep = 0.1;  // s, first to last point

using test::Field;

// x y z intensity (float32) and the driver's time field; point k fired k/(n-1) * kSweep after
// the first, which fired at the stamp.
sensor_msgs::PointCloud2 DriverCloud(Driver d, const std::string& frame) {
  sensor_msgs::PointCloud2 c =
      test::Cloud(test::Header(kStamp, frame.c_str()), test::DriverFields(d), 24, kPoints);
  for (uint32_t k = 0; k < static_cast<uint32_t>(kPoints); ++k) {
    const float xyzi[4] = {5.0f + k, 1.0f, 0.5f, 7.0f};
    test::Put(c, k, 0, xyzi);
    test::PutDriverTime(c, k, d, kStamp, kSweep * k / (kPoints - 1), static_cast<uint8_t>(k % 6));
  }
  return c;
}

geometry_msgs::TransformStamped Tf(const char* parent, const char* child, const SE3& T) {
  return test::Tf(parent, child, T, ros::Time(kStamp));
}

const SE3 kBaseImu(Eigen::Quaterniond(Eigen::AngleAxisd(0.3, Eigen::Vector3d::UnitZ())),
                   Eigen::Vector3d(0.1, 0.0, 0.2));
const SE3 kBaseLidar(Eigen::Quaterniond(Eigen::AngleAxisd(-0.5, Eigen::Vector3d::UnitX())),
                     Eigen::Vector3d(0.4, -0.1, 1.2));

// One cloud on /points, IMU on /imu/data (frame imu_link), optionally /tf_static with
// base_link -> imu_link and base_link -> /velodyne (a leading slash, as ROS 1 drivers write).
fs::path WriteDriverBag(Driver d, bool with_tf) {
  const fs::path path = TempDir() / ("driver_" + std::to_string(static_cast<int>(d)) +
                                     (with_tf ? "_tf" : "") + ".bag");
  rosbag::Bag bag(path.string(), rosbag::bagmode::Write);
  for (int k = 0; k < 20; ++k) {
    sensor_msgs::Imu m;
    m.header.stamp = ros::Time(kStamp - 0.5 + 0.05 * k);
    m.header.frame_id = "imu_link";
    m.linear_acceleration.z = 9.81;
    bag.write("/imu/data", m.header.stamp, m);
  }
  bag.write("/points", ros::Time(kStamp + 0.1), DriverCloud(d, "/velodyne"));
  if (with_tf) {
    rosbag_detail::TfMessage tf;
    tf.transforms = {Tf("base_link", "imu_link", kBaseImu),
                     Tf("base_link", "velodyne", kBaseLidar)};
    bag.write("/tf_static", ros::Time(kStamp - 1.0), tf);
  }
  bag.close();
  return path;
}

SensorLog ReadByType(const fs::path& bag) {
  RosbagOptions o;
  o.select_by_type = true;
  return ReadRosbag(bag.string(), o);
}

TEST(RosbagPointTimes, EveryDriverFieldGivesTheFiringTimes) {
  const struct {
    Driver d;
    const char* field;
  } cases[] = {{Driver::kVelodyne, "'time'"},
               {Driver::kOuster, "'t'"},
               {Driver::kHesai, "'timestamp'"},
               {Driver::kLivox, "'offset_time'"}};
  for (const auto& c : cases) {
    SCOPED_TRACE(c.field);
    const SensorLog log = ReadByType(WriteDriverBag(c.d, false));
    ASSERT_EQ(log.scans.size(), 1u);
    EXPECT_TRUE(Contains(log.notes, std::string("per-point time from field ") + c.field));
    const LidarScan scan = log.LoadScan(0);
    ASSERT_TRUE(scan.has_point_times);
    ASSERT_EQ(scan.points.size(), static_cast<size_t>(kPoints));
    for (int k = 0; k < kPoints; ++k) {
      // float32 seconds hold 1e-8 s here; absolute float64 seconds ~1e-13 s at 1000 s.
      EXPECT_NEAR(scan.points[k].dt_s, kSweep * k / (kPoints - 1), 1e-7) << k;
    }
    EXPECT_NEAR(NsToSec(log.scans[0].t_end_ns - log.scans[0].t_start_ns), kSweep, 1e-6);
    EXPECT_EQ(log.scans[0].t_start_ns, SecToNs(kStamp));
    if (c.d == Driver::kLivox) {
      EXPECT_EQ(scan.points[7].ring, 1);  // `line`
    }
  }
}

TEST(RosbagPointTimes, NoTimeFieldIsSaidOnceAndNotDeskewed) {
  const SensorLog log = ReadByType(WriteDriverBag(Driver::kNone, false));
  ASSERT_EQ(log.scans.size(), 1u);
  EXPECT_FALSE(log.LoadScan(0).has_point_times);
  int said = 0;
  for (const std::string& n : log.notes) said += n.find("not deskewed") != std::string::npos;
  EXPECT_EQ(said, 1);
  EXPECT_EQ(log.scans[0].t_start_ns, log.scans[0].t_end_ns);
}

TEST(RosbagExtrinsics, LidarImuFromTfStaticElseIdentityWithANote) {
  const SensorLog with = ReadByType(WriteDriverBag(Driver::kOuster, true));
  ASSERT_TRUE(with.extrinsics.has_T_b_l);
  const SE3 want = kBaseImu.Inverse() * kBaseLidar;  // T_imu_lidar
  EXPECT_LT((with.extrinsics.T_b_l.p - want.p).norm(), 1e-9);
  EXPECT_LT(with.extrinsics.T_b_l.q.angularDistance(want.q), 1e-9);
  EXPECT_TRUE(Contains(with.notes, "T_b_l from /tf_static (imu_link <- velodyne)"));

  const SensorLog without = ReadByType(WriteDriverBag(Driver::kOuster, false));
  EXPECT_FALSE(without.extrinsics.has_T_b_l);
  EXPECT_LT(without.extrinsics.T_b_l.p.norm(), 1e-12);
  EXPECT_LT(without.extrinsics.T_b_l.q.angularDistance(Eigen::Quaterniond::Identity()), 1e-12);
  EXPECT_TRUE(Contains(without.notes, "T_b_l not in the bag (the bag has no /tf_static)"));
}

TEST(RosbagExtrinsics, TreeWalkedBothWays) {
  using rosbag_detail::ResolveTransform;
  using rosbag_detail::StaticTransform;
  const SE3 a(Eigen::Quaterniond(Eigen::AngleAxisd(0.2, Eigen::Vector3d::UnitY())),
              Eigen::Vector3d(1, 2, 3));
  const std::vector<StaticTransform> edges = {
      {"base", "imu", kBaseImu}, {"base", "mount", kBaseLidar}, {"mount", "lidar", a}};
  SE3 T;
  ASSERT_TRUE(ResolveTransform(edges, "imu", "lidar", &T));
  const SE3 want = kBaseImu.Inverse() * kBaseLidar * a;
  EXPECT_LT((T.p - want.p).norm(), 1e-9);
  EXPECT_FALSE(ResolveTransform(edges, "imu", "gps", &T));
}

}  // namespace
}  // namespace fusemap
