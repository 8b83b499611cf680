// PCD and PLY files: round trips, the real PCDs (plain x y z intensity, and extra fields in
// packed records), ascii bodies, and clear errors on a missing x/y/z field or a short body.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "fusemap/core/error.h"
#include "fusemap/io/pcd.h"
#include "fusemap/io/ply.h"
#include "test_support.h"

namespace fusemap {
namespace {

std::string TempPath(const std::string& name) {
  const auto dir = std::filesystem::path(FUSEMAP_BINARY_DIR) / "tests_tmp";
  std::filesystem::create_directories(dir);
  return (dir / name).string();
}

std::vector<LidarPoint> SomePoints() {
  std::vector<LidarPoint> pts(100);
  for (size_t i = 0; i < pts.size(); ++i) {
    pts[i].x = 0.5f * static_cast<float>(i);
    pts[i].y = -1.25f * static_cast<float>(i);
    pts[i].z = 3.0f + 0.01f * static_cast<float>(i);
    pts[i].intensity = static_cast<float>(i % 7);
  }
  return pts;
}

TEST(Pcd, BinaryRoundTrip) {
  const auto pts = SomePoints();
  const std::string path = TempPath("round.pcd");
  WritePcdBinary(path, pts);
  PcdHeader h;
  const LidarScan back = ReadPcd(path, &h);
  ASSERT_EQ(back.points.size(), pts.size());
  EXPECT_EQ(h.data, "binary");
  EXPECT_EQ(h.fields, (std::vector<std::string>{"x", "y", "z", "intensity"}));
  for (size_t i = 0; i < pts.size(); ++i) {
    EXPECT_EQ(back.points[i].x, pts[i].x);
    EXPECT_EQ(back.points[i].y, pts[i].y);
    EXPECT_EQ(back.points[i].z, pts[i].z);
    EXPECT_EQ(back.points[i].intensity, pts[i].intensity);
  }
}

TEST(Ply, BinaryRoundTrip) {
  const auto pts = SomePoints();
  const std::string path = TempPath("round.ply");
  WritePlyBinary(path, pts);
  const LidarScan back = ReadPly(path);
  ASSERT_EQ(back.points.size(), pts.size());
  for (size_t i = 0; i < pts.size(); ++i) {
    EXPECT_EQ(back.points[i].x, pts[i].x);
    EXPECT_EQ(back.points[i].intensity, pts[i].intensity);
  }
}

TEST(Pcd, ReadsRealHdlScan) {
  FUSEMAP_REQUIRE_DATA("lidar/scan_pair_hdl/251370668.pcd");
  const LidarScan s = ReadPcd((test::DataDir() / "lidar/scan_pair_hdl/251370668.pcd").string());
  EXPECT_EQ(s.points.size(), 69088u);
  EXPECT_FALSE(s.has_point_times);
}

TEST(Pcd, ReadsPackedRecordsWithExtraFields) {
  FUSEMAP_REQUIRE_DATA("lidar/scan_pair_sad/first.pcd");
  PcdHeader h;
  const LidarScan s = ReadPcd((test::DataDir() / "lidar/scan_pair_sad/first.pcd").string(), &h);
  EXPECT_EQ(s.points.size(), 24475u);
  ASSERT_EQ(h.fields.size(), 9u);
  // Packed 24-byte records: a wrong offset would scramble x y z into garbage magnitudes.
  size_t sane = 0;
  uint16_t max_ring = 0;
  for (const auto& p : s.points) {
    const double r = std::sqrt(p.x * p.x + p.y * p.y + p.z * p.z);
    if (std::isfinite(r) && r < 200.0) ++sane;
    max_ring = std::max(max_ring, p.ring);
  }
  EXPECT_EQ(sane, s.points.size());
  EXPECT_GT(max_ring, 0);
  EXPECT_LT(max_ring, 128);
}

TEST(Pcd, AsciiBody) {
  const std::string path = TempPath("ascii.pcd");
  std::ofstream(path) << "VERSION 0.7\nFIELDS x y z time\nSIZE 4 4 4 4\nTYPE F F F F\n"
                         "COUNT 1 1 1 1\nWIDTH 2\nHEIGHT 1\nPOINTS 2\nDATA ascii\n"
                         "1 2 3 -0.05\nnan 0 0 0.01\n";
  const LidarScan s = ReadPcd(path);
  ASSERT_EQ(s.points.size(), 2u);
  EXPECT_TRUE(s.has_point_times);
  EXPECT_FLOAT_EQ(s.points[0].z, 3.f);
  EXPECT_FLOAT_EQ(s.points[0].dt_s, -0.05f);
  EXPECT_TRUE(std::isnan(s.points[1].x));
}

TEST(Pcd, MissingXyzIsAnInputErrorNamingTheFields) {
  const std::string path = TempPath("noxyz.pcd");
  std::ofstream(path) << "VERSION 0.7\nFIELDS x y intensity\nSIZE 4 4 4\nTYPE F F F\n"
                         "COUNT 1 1 1\nWIDTH 1\nHEIGHT 1\nPOINTS 1\nDATA ascii\n1 2 3\n";
  try {
    ReadPcd(path);
    FAIL() << "no error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("x/y/z"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("x y intensity"), std::string::npos) << e.what();
  }
}

TEST(Pcd, TruncatedBinaryBodyIsAnInputError) {
  const std::string path = TempPath("short.pcd");
  {
    std::ofstream f(path, std::ios::binary);
    f << "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 10\nHEIGHT 1\n"
         "POINTS 10\nDATA binary\n";
    const float v[3] = {1, 2, 3};
    f.write(reinterpret_cast<const char*>(v), sizeof v);
  }
  EXPECT_THROW(ReadPcd(path), InputError);
  EXPECT_THROW(ReadPcd(TempPath("does_not_exist.pcd")), InputError);
}

TEST(Pcd, HeaderCountMismatchIsAnInputError) {
  const std::string path = TempPath("mismatch.pcd");
  std::ofstream(path) << "VERSION 0.7\nFIELDS x y z\nSIZE 4 4\nTYPE F F F\nCOUNT 1 1 1\n"
                         "WIDTH 1\nHEIGHT 1\nPOINTS 1\nDATA ascii\n1 2 3\n";
  EXPECT_THROW(ReadPcd(path), InputError);
}

}  // namespace
}  // namespace fusemap
