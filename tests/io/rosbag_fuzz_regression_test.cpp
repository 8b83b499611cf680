// Point clouds the bag fuzz target's seeds (fuzz/make_seed_bag.cpp) showed the ROS1 reader
// accepting with undefined behaviour or a NaN: a ring beyond uint16 (float-to-uint16 cast), a NaN
// intensity on a finite point, and a point time of 1e30 s (its int64 nanoseconds overflowed).
// Each is now an InputError naming the value.
#include <gtest/gtest.h>
#include <rosbag/bag.h>
#include <sensor_msgs/PointCloud2.h>

#include <cmath>
#include <filesystem>
#include <string>
#include <vector>

#include "fusemap/core/error.h"
#include "fusemap/io/rosbag_reader.h"
#include "ros1_messages.h"

namespace fusemap {
namespace {

namespace fs = std::filesystem;

// Three points, x y z intensity (float32) at 0..15, then `extra` at offset 16 with the given
// datatype and, in the middle point, the given value; point_step 24.
std::string WriteCloudBag(const std::string& name, const char* extra, uint8_t datatype,
                          double value, bool nan_intensity = false) {
  std::vector<sensor_msgs::PointField> fields = test::XyziFields();
  fields.push_back(test::Field(extra, 16, datatype));
  sensor_msgs::PointCloud2 c = test::Cloud(test::Header(100.0, ""), fields, 24, 3);
  for (uint32_t k = 0; k < 3; ++k) {
    const float xyzi[4] = {1.0f + k, 2.0f, 3.0f, k == 1 && nan_intensity ? NAN : 5.0f};
    test::Put(c, k, 0, xyzi);
  }
  if (datatype == sensor_msgs::PointField::FLOAT64) {
    test::Put(c, 1, 16, value);
  } else {
    test::Put(c, 1, 16, static_cast<float>(value));
  }
  const fs::path dir = fs::path(FUSEMAP_BINARY_DIR) / "tests" / "wheel" / "fuzz_regressions";
  fs::create_directories(dir);
  const std::string path = (dir / name).string();
  rosbag::Bag bag(path, rosbag::bagmode::Write);
  bag.write("/points", ros::Time(100.001), c);
  bag.close();
  return path;
}

std::string InputErrorOf(const std::string& bag) {
  RosbagOptions o;
  o.topics.lidar = "/points";
  try {
    ReadRosbag(bag, o);
  } catch (const InputError& e) {
    return e.what();
  }
  ADD_FAILURE() << "no InputError for " << bag;
  return {};
}

TEST(RosbagFuzzRegression, RingBeyondUint16IsAnInputError) {
  const std::string bag = WriteCloudBag("ring.bag", "ring", sensor_msgs::PointField::FLOAT32, 1e9);
  EXPECT_NE(InputErrorOf(bag).find("ring is not in 0..65535"), std::string::npos);
}

TEST(RosbagFuzzRegression, NanIntensityOfAFinitePointIsAnInputError) {
  const std::string bag =
      WriteCloudBag("intensity.bag", "ring", sensor_msgs::PointField::UINT16, 3, true);
  EXPECT_NE(InputErrorOf(bag).find("intensity is not finite"), std::string::npos);
}

TEST(RosbagFuzzRegression, PointTimeFarFromTheStampIsAnInputError) {
  const std::string bag = WriteCloudBag("time.bag", "time", sensor_msgs::PointField::FLOAT64, 1e30);
  EXPECT_NE(InputErrorOf(bag).find("more than a day from the stamp"), std::string::npos);
  // A sweep of 0.1 s still reads, its times kept.
  const std::string ok =
      WriteCloudBag("time_ok.bag", "time", sensor_msgs::PointField::FLOAT64, 0.1);
  RosbagOptions o;
  o.topics.lidar = "/points";
  const SensorLog log = ReadRosbag(ok, o);
  ASSERT_EQ(log.scans.size(), 1u);
  EXPECT_NEAR(log.LoadScan(0).points.at(1).dt_s, 0.1, 1e-7);
}

}  // namespace
}  // namespace fusemap
