// Bag messages the ROS 2 fuzz targets (fuzz/fuzz_rosbag2_*.cpp) showed a reader accepting with a
// non-finite value, written here into a ROS 1 and a ROS 2 bag alike: each must now give an
// InputError or a log holding only finite values.
#include <gtest/gtest.h>
#include <rosbag/bag.h>
#include <unistd.h>

#include <filesystem>
#include <limits>
#include <string>

#include "fusemap/core/error.h"
#include "fusemap/io/rosbag2_reader.h"
#include "fusemap/io/rosbag_reader.h"
#include "rosbag2_test_writer.h"

namespace fusemap {
namespace {

namespace fs = std::filesystem;

fs::path TempPath(const std::string& name) {
  const fs::path d = fs::path(FUSEMAP_BINARY_DIR) / "tests" / "io" /
                     ("bag_fuzz_regressions_" + std::to_string(::getpid()));
  fs::create_directories(d);
  return d / name;
}

// Two fixes whose (finite, positive-diagonal) covariance holds the largest double off the
// diagonal, symmetric: cov + cov^T overflowed to +inf in the symmetrized covariance.
std::vector<sensor_msgs::NavSatFix> HugeCovarianceFixes() {
  std::vector<sensor_msgs::NavSatFix> fixes(2);
  for (size_t k = 0; k < fixes.size(); ++k) {
    sensor_msgs::NavSatFix& f = fixes[k];
    f.header.stamp = ros::Time(100 + static_cast<int>(k), 0);
    f.header.frame_id = "gps";
    f.latitude = 48.0;
    f.longitude = 11.0;
    f.position_covariance = {1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0};
    f.position_covariance[1] = f.position_covariance[3] = std::numeric_limits<double>::max();
    f.position_covariance_type = sensor_msgs::NavSatFix::COVARIANCE_TYPE_KNOWN;
  }
  return fixes;
}

void ExpectFiniteFixesOrInputError(const std::function<SensorLog()>& read) {
  try {
    const SensorLog log = read();
    ASSERT_EQ(log.gnss.size(), 2u);
    for (const GnssFix& f : log.gnss) EXPECT_TRUE(f.cov_enu.allFinite()) << f.cov_enu;
  } catch (const InputError&) {
    SUCCEED();
  }
}

RosbagOptions FixOnly() {
  RosbagOptions o;
  o.topics.gnss = "/fix";
  return o;
}

TEST(BagFuzzRegression, Ros2FixCovarianceNearDoubleMaxStaysFinite) {
  const fs::path folder = TempPath("huge_cov_ros2");
  {
    test::Rosbag2Writer bag(folder);
    for (const sensor_msgs::NavSatFix& f : HugeCovarianceFixes()) {
      bag.Write("/fix", "sensor_msgs/msg/NavSatFix", f.header.stamp.toNSec(), test::ToCdr(f));
    }
  }
  ExpectFiniteFixesOrInputError([&] { return ReadRosbag2(folder.string(), FixOnly()); });
}

TEST(BagFuzzRegression, Ros1FixCovarianceNearDoubleMaxStaysFinite) {
  const std::string path = TempPath("huge_cov_ros1.bag").string();
  {
    rosbag::Bag bag(path, rosbag::bagmode::Write);
    for (const sensor_msgs::NavSatFix& f : HugeCovarianceFixes()) {
      bag.write("/fix", f.header.stamp, f);
    }
  }
  ExpectFiniteFixesOrInputError([&] { return ReadRosbag(path, FixOnly()); });
}

// Found reading ReadRosbag2Info while writing fuzz_rosbag2_bag: record stamps near both ends of
// int64 (a damaged or hand-made messages table) overflowed last - first (signed overflow; in a
// release build a negative rate).
TEST(BagFuzzRegression, Ros2InfoOfStampsAtTheInt64EndsHasAPositiveRate) {
  const fs::path folder = TempPath("int64_stamps_ros2");
  {
    test::Rosbag2Writer bag(folder);
    sensor_msgs::Imu imu;
    for (int k = 0; k < 2; ++k) {
      imu.header.stamp = ros::Time(100 + k, 0);
      bag.Write("/imu", "sensor_msgs/msg/Imu", imu.header.stamp.toNSec(), test::ToCdr(imu));
    }
  }
  sqlite3* db = nullptr;
  ASSERT_EQ(sqlite3_open((folder / "bag_0.db3").c_str(), &db), SQLITE_OK);
  const char* sql =
      "UPDATE messages SET timestamp = -9000000000000000000 WHERE id = 1;"
      "UPDATE messages SET timestamp = 9000000000000000000 WHERE id = 2;";
  EXPECT_EQ(sqlite3_exec(db, sql, nullptr, nullptr, nullptr), SQLITE_OK);
  sqlite3_close(db);
  const BagInfo info = ReadRosbag2Info(folder.string());
  ASSERT_EQ(info.topics.size(), 1u);
  EXPECT_EQ(info.topics[0].count, 2u);
  // One interval of 1.8e19 ns: 1 / 1.8e10 s.
  EXPECT_NEAR(info.topics[0].rate_hz, 1.0 / 1.8e10, 1e-15);
}

}  // namespace
}  // namespace fusemap
