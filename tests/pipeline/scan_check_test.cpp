// The checks a scan passes before the front end sees it: a real-looking scan passes, scans of
// corrupt files (random floats, one point repeated, a line of points) fail with their reason.
#include "fusemap/pipeline/scan_check.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <random>

namespace fusemap::pipeline {
namespace {

LidarPoint Point(double x, double y, double z) {
  LidarPoint p;
  p.x = static_cast<float>(x);
  p.y = static_cast<float>(y);
  p.z = static_cast<float>(z);
  return p;
}

// A street: ground at -1.8 m and two walls 8 m to each side, out to 60 m.
LidarScan Street() {
  LidarScan s;
  for (int i = 0; i < 3000; ++i) {
    const double a = 2.0 * M_PI * i / 3000.0;
    const double r = 5.0 + 55.0 * (i % 97) / 97.0;
    s.points.push_back(Point(r * std::cos(a), r * std::sin(a), -1.8));
    s.points.push_back(Point(r * std::cos(a), (i % 2 ? 8.0 : -8.0), 0.01 * (i % 300)));
  }
  return s;
}

TEST(ScanCheck, RealLookingScanPasses) { EXPECT_EQ(CheckScan(Street()), ScanFault::kNone); }

TEST(ScanCheck, RandomBytesAreBeyondTheSensorRange) {
  // A .bin file of random bytes, read as float32 x y z intensity (finite ones only, as the
  // reader keeps them).
  std::mt19937 rng(11);
  LidarScan s;
  while (s.points.size() < 20000) {
    float v[4];
    for (float& f : v) {
      const uint32_t bits = rng();
      std::memcpy(&f, &bits, sizeof f);
    }
    if (!std::isfinite(v[0]) || !std::isfinite(v[1]) || !std::isfinite(v[2])) continue;
    s.points.push_back(Point(v[0], v[1], v[2]));
  }
  EXPECT_EQ(CheckScan(s), ScanFault::kBeyondRange);
  EXPECT_STREQ(ScanFaultName(ScanFault::kBeyondRange), "beyond_sensor_range");
}

TEST(ScanCheck, AFewFarEchoesAreTolerated) {
  LidarScan s = Street();
  for (int i = 0; i < 30; ++i) s.points.push_back(Point(2000.0, 0.0, 0.0));  // 0.5 %
  EXPECT_EQ(CheckScan(s), ScanFault::kNone);
  for (int i = 0; i < 100; ++i) s.points.push_back(Point(2000.0, 0.0, 0.0));  // 2 %
  EXPECT_EQ(CheckScan(s), ScanFault::kBeyondRange);
}

TEST(ScanCheck, OnePointRepeatedAndPointsOnALine) {
  LidarScan one;
  for (int i = 0; i < 1000; ++i) one.points.push_back(Point(3.0, 4.0, 0.5));
  EXPECT_EQ(CheckScan(one), ScanFault::kSinglePoint);
  LidarScan line;
  for (int i = 0; i < 1000; ++i) line.points.push_back(Point(0.05 * i, 0.0, 0.0));
  EXPECT_EQ(CheckScan(line), ScanFault::kNoSpread);
  LidarScan blob;
  for (int i = 0; i < 1000; ++i) {
    blob.points.push_back(Point(10.0 + 0.01 * (i % 3), 0.01 * (i % 5), 0.01 * (i % 7)));
  }
  EXPECT_EQ(CheckScan(blob), ScanFault::kNoSpread);
  // Too few points to judge: left to the front end.
  LidarScan two;
  two.points = {Point(1, 1, 1), Point(1, 1, 1)};
  EXPECT_EQ(CheckScan(two), ScanFault::kNone);
}

}  // namespace
}  // namespace fusemap::pipeline
