// Inputs the fuzz targets (fuzz/) found to break a reader, written out here byte for byte: each
// must now give an InputError (or a result holding only finite values), never a crash, undefined
// behaviour, another exception type or a NaN.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <string>

#include "fusemap/core/error.h"
#include "fusemap/io/euroc_csv.h"
#include "fusemap/io/kitti_oxts.h"
#include "fusemap/io/kitti_time.h"
#include "fusemap/io/kitti_velodyne.h"
#include "fusemap/io/pcd.h"
#include "fusemap/io/ply.h"
#include "fusemap/io/trajectory_io.h"

namespace fusemap {
namespace {

namespace fs = std::filesystem;

// Writes the bytes to a file of this test binary's folder and returns its path.
std::string WriteBytes(const std::string& name, const std::string& bytes) {
  const fs::path dir = fs::path(FUSEMAP_BINARY_DIR) / "tests" / "io" / "fuzz_regressions";
  fs::create_directories(dir);
  const fs::path path = dir / name;
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  return path.string();
}

// The InputError's message, or a test failure when none (or another type) is thrown.
template <typename F>
std::string InputErrorOf(F&& read) {
  try {
    read();
  } catch (const InputError& e) {
    return e.what();
  }
  ADD_FAILURE() << "no InputError";
  return {};
}

// fuzz_tum: a ten-digit stamp overflowed int64 nanoseconds (signed overflow) in the exact path.
TEST(FuzzRegressionTum, TenDigitStampBeyondInt64IsAnInputError) {
  const std::string path = WriteBytes("stamp_overflow.tum", "9999999999.5 1 2 3 0 0 0 1\n");
  EXPECT_NE(InputErrorOf([&] { ReadTumTrajectory(path); }).find("out of range"), std::string::npos);
  // The largest stamp still accepted converts exactly.
  const std::string ok = WriteBytes("stamp_max.tum", "9200000000.000000001 1 2 3 0 0 0 1\n");
  EXPECT_EQ(ReadTumTrajectory(ok).t_ns[0], 9200000000000000001);
}

// fuzz_kitti_timestamps: years past 2262 overflowed int64 nanoseconds (signed overflow).
TEST(FuzzRegressionKittiTime, YearsBeyondInt64NanosecondsAreAnInputError) {
  const std::string path = WriteBytes("year_4011.txt", "4011-09-26 14:14:10.924614488\n");
  EXPECT_NE(InputErrorOf([&] { ReadKittiTimestamps(path); }).find("year out of range"),
            std::string::npos);
  EXPECT_THROW(ParseKittiTimestamp("1677-12-31 23:59:59"), InputError);
  EXPECT_EQ(ParseKittiTimestamp("2261-12-31 23:59:59.999999999"),
            ParseKittiTimestamp("1970-01-01 00:00:00") + 9214646399999999999);
}

// Ten whole-second digits overflowed int64 nanoseconds in ParseSecondsToNs (times.txt).
TEST(FuzzRegressionKittiTime, TenDigitSecondsBeyondInt64AreAnInputError) {
  EXPECT_THROW(ParseSecondsToNs("9999999999.5"), InputError);
  EXPECT_EQ(ParseSecondsToNs("9000000000.000000001"), 9000000000000000001);
}

// fuzz_pcd: a WIDTH far beyond the file was allocated before the body was read (ASan:
// allocation-size-too-big; std::bad_alloc without it).
TEST(FuzzRegressionPcd, PointCountBeyondTheFileIsAnInputError) {
  const std::string path = WriteBytes(
      "width.pcd",
      "FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH 100000000000\nHEIGHT 1\nDATA binary\n");
  EXPECT_NE(InputErrorOf([&] { ReadPcd(path); }).find("more than the 0 bytes"), std::string::npos);
  const std::string wrap =
      WriteBytes("wrap.pcd",
                 "FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH 4294967296\nHEIGHT 4294967296\n"
                 "DATA ascii\n");
  EXPECT_NE(InputErrorOf([&] { ReadPcd(wrap); }).find("overflows"), std::string::npos);
}

// fuzz_pcd: a ring value beyond uint16 was cast to uint16 (undefined behaviour).
TEST(FuzzRegressionPcd, RingBeyondUint16IsAnInputError) {
  const std::string path =
      WriteBytes("ring.pcd",
                 "FIELDS x y z ring\nSIZE 4 4 4 4\nTYPE F F F F\nWIDTH 1\nDATA ascii\n1 2 3 1e9\n");
  EXPECT_NE(InputErrorOf([&] { ReadPcd(path); }).find("ring"), std::string::npos);
  const std::string ok = WriteBytes(
      "ring_ok.pcd",
      "FIELDS x y z ring\nSIZE 4 4 4 2\nTYPE F F F U\nWIDTH 1\nDATA ascii\n1 2 3 65535\n");
  EXPECT_EQ(ReadPcd(ok).points.at(0).ring, 65535);
}

// An ascii value beyond int64 for an integer field was cast to int64 (undefined behaviour), and
// an intensity beyond float became +inf in a point with finite x/y/z.
TEST(FuzzRegressionPcd, AsciiValuesBeyondTheirFieldAreAnInputError) {
  const std::string big_int = WriteBytes(
      "int.pcd", "FIELDS x y z t\nSIZE 4 4 4 4\nTYPE F F F U\nWIDTH 1\nDATA ascii\n1 2 3 1e30\n");
  EXPECT_NE(InputErrorOf([&] { ReadPcd(big_int); }).find("integer"), std::string::npos);
  const std::string inf =
      WriteBytes("inf.pcd",
                 "FIELDS x y z intensity\nSIZE 4 4 4 4\nTYPE F F F F\nWIDTH 1\nDATA ascii\n"
                 "1 2 3 1e300\n");
  EXPECT_NE(InputErrorOf([&] { ReadPcd(inf); }).find("non-finite intensity"), std::string::npos);
  // NaN points of organized clouds stay as they are.
  const std::string nan = WriteBytes(
      "nan.pcd", "FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH 2\nDATA ascii\nnan nan nan\n1 2 3\n");
  const LidarScan scan = ReadPcd(nan);
  ASSERT_EQ(scan.points.size(), 2u);
  EXPECT_TRUE(std::isnan(scan.points[0].x));
}

// fuzz_ply: a vertex count beyond the file was allocated up front (ASan: out of memory).
TEST(FuzzRegressionPly, VertexCountBeyondTheFileIsAnInputError) {
  const std::string path =
      WriteBytes("count.ply",
                 "ply\nformat ascii 1.0\nelement vertex 10000000000\nproperty float x\n"
                 "property float y\nproperty float z\nend_header\n");
  EXPECT_NE(InputErrorOf([&] { ReadPly(path); }).find("vertices, more than"), std::string::npos);
}

// fuzz_ply: an ascii coordinate beyond float was accepted as +inf.
TEST(FuzzRegressionPly, NonFiniteVertexIsAnInputError) {
  const std::string path =
      WriteBytes("inf.ply",
                 "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\n"
                 "property float z\nend_header\n1e300 0 0\n");
  EXPECT_NE(InputErrorOf([&] { ReadPly(path); }).find("vertex 0"), std::string::npos);
  const std::string nan_bin = WriteBytes(
      "nan.ply", std::string("ply\nformat binary_little_endian 1.0\nelement vertex 1\n"
                             "property float x\nproperty float y\nproperty float z\nend_header\n") +
                     std::string("\x00\x00\xc0\x7f\x00\x00\x00\x00\x00\x00\x00\x00", 12));
  EXPECT_NE(InputErrorOf([&] { ReadPly(nan_bin); }).find("non-finite"), std::string::npos);
}

// fuzz_velodyne: a text coordinate beyond float range was kept as +inf.
TEST(FuzzRegressionVelodyne, TextValueBeyondFloatIsAnInputError) {
  const std::string path = WriteBytes("beyond_float.txt", "1 2 3 4\n1e39 0 0 1\n");
  EXPECT_NE(InputErrorOf([&] { ReadVelodyneTxt(path); }).find("beyond float"), std::string::npos);
}

// fuzz_euroc_imu: the gap between two far-apart stamps overflowed int64 (signed overflow).
TEST(FuzzRegressionEuroc, GapBetweenFarApartStampsIsAnInputError) {
  const std::string path = WriteBytes("far_apart.csv",
                                      "-9000000000000000000,0,0,0,0,0,9.8\n"
                                      "9000000000000000000,0,0,0,0,0,9.8\n");
  EXPECT_NE(InputErrorOf([&] { ReadEurocImu(path); }).find("gap of"), std::string::npos);
}

// fuzz_oxts: a packet at latitude -90 was accepted and its devkit Mercator position was -inf.
TEST(FuzzRegressionOxts, PacketAtAPoleIsAnInputError) {
  const std::string fields =
      " 8.4 112 0 0 0 0 0 0 0 0 0 0 9.8 0 0 9.8 0 0 0 0 0 0 0.5 0.07 4 10 4 4 0";
  EXPECT_THROW(ParseOxtsLine("-90" + fields, "packet", 1), InputError);
  EXPECT_THROW(ParseOxtsLine("90" + fields, "packet", 1), InputError);
  const OxtsPacket p = ParseOxtsLine("-89.999" + fields, "packet", 1);
  for (const StampedPose& s : OxtsPosesKittiMercator({p, p})) EXPECT_TRUE(s.p.allFinite());
}

}  // namespace
}  // namespace fusemap
