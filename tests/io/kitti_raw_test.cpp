// ReadKittiRaw on small drives written here: the values land where they should, and every kind of
// bad input is an InputError naming the file and line.
#include "fusemap/io/kitti_raw.h"

#include <gtest/gtest.h>

#include <cmath>

#include "fusemap/core/error.h"
#include "fusemap/io/kitti_calib.h"
#include "fusemap/io/kitti_oxts.h"
#include "fusemap/io/kitti_time.h"
#include "kitti_test_util.h"

namespace fusemap {
namespace {

using test::ExpectInputError;
using test::WriteText;

TEST(KittiRaw, SyntheticDriveValues) {
  const auto drive = test::WriteSyntheticDrive(test::ScratchDir("values"), 5);
  const SensorLog log = ReadKittiRaw(drive.string());
  ASSERT_EQ(log.imu.size(), 5u);
  ASSERT_EQ(log.gnss.size(), 5u);
  ASSERT_EQ(log.wheel.size(), 5u);
  ASSERT_EQ(log.scans.size(), 5u);
  ASSERT_EQ(log.ground_truth.size(), 5u);
  const int64_t t0 = ParseKittiTimestamp("2011-01-02 10:00:00.000000007");
  EXPECT_EQ(log.imu[0].t_ns, t0);
  EXPECT_EQ(log.imu[3].t_ns, t0 + 300000000);
  EXPECT_TRUE(log.imu[1].acc.isApprox(Eigen::Vector3d(0.1, 0.2, 9.8)));
  EXPECT_TRUE(log.imu[1].gyro.isApprox(Eigen::Vector3d(0.001, 0.002, 0.05)));
  EXPECT_DOUBLE_EQ(log.wheel[2].speed, 5.0);
  EXPECT_DOUBLE_EQ(log.gnss[1].lat_deg, 49.00001);
  EXPECT_DOUBLE_EQ(log.gnss[1].cov_enu(0, 0), 0.25 * 0.25);
  EXPECT_DOUBLE_EQ(log.gnss[1].cov_enu(2, 2), 0.5 * 0.5);
  EXPECT_EQ(log.gnss[1].status, 6);

  // Scans: stamps and sweep interval, loaded on demand.
  EXPECT_EQ(log.scans[2].t_ns, t0 + 200000000);
  EXPECT_EQ(log.scans[2].t_start_ns, t0 + 200000000 - 6);
  EXPECT_EQ(log.scans[2].t_end_ns, t0 + 250000000 - 7);
  const LidarScan scan = log.LoadScan(2);
  ASSERT_EQ(scan.points.size(), 1u);
  EXPECT_FLOAT_EQ(scan.points[0].x, 12.f);
  EXPECT_EQ(scan.t_ns, log.scans[2].t_ns);
  EXPECT_EQ(scan.t_end_ns, log.scans[2].t_end_ns);
  EXPECT_FALSE(scan.has_point_times);

  // T_b_l is the inverse of calib_imu_to_velo (R = Rz(90 deg), T = (-0.8, 0.3, -0.8)).
  const SE3 T_l_b = log.extrinsics.T_b_l.Inverse();
  EXPECT_TRUE(T_l_b.p.isApprox(Eigen::Vector3d(-0.8, 0.3, -0.8)));
  EXPECT_TRUE((T_l_b * Eigen::Vector3d(1, 0, 0) - T_l_b.p).isApprox(Eigen::Vector3d(0, 1, 0)));

  // Ground truth: ENU at the first packet; 1e-5 deg of latitude ~ 1.11 m north per frame.
  EXPECT_LT(log.ground_truth[0].p.norm(), 1e-9);
  EXPECT_NEAR(log.ground_truth[4].p.y(), 4 * 1.1116, 0.01);
  EXPECT_NEAR(log.ground_truth[4].p.x(), 0.0, 1e-6);
  const Eigen::Matrix3d R = log.ground_truth[0].q.toRotationMatrix();
  EXPECT_NEAR(std::atan2(R(1, 0), R(0, 0)), 0.5, 1e-9);  // yaw of the body x axis from east

  // The merged stream holds everything once, in time order.
  const auto ev = log.Events();
  EXPECT_EQ(ev.size(), 20u);
  for (size_t i = 1; i < ev.size(); ++i) EXPECT_LE(ev[i - 1].t_ns, ev[i].t_ns);
}

TEST(KittiRaw, OxtsAttitudeFollowsDataformat) {
  OxtsPacket p;
  // Positive pitch = front down: body x points below the horizon.
  p.pitch = 0.3;
  EXPECT_LT((OxtsAttitude(p) * Eigen::Vector3d::UnitX()).z(), -0.29);
  // Positive roll = left side up: body y points above the horizon.
  p = OxtsPacket();
  p.roll = 0.3;
  EXPECT_GT((OxtsAttitude(p) * Eigen::Vector3d::UnitY()).z(), 0.29);
  // Yaw 0 = east, counter-clockwise: yaw = 90 deg points body x north.
  p = OxtsPacket();
  p.yaw = M_PI / 2;
  EXPECT_TRUE(
      (OxtsAttitude(p) * Eigen::Vector3d::UnitX()).isApprox(Eigen::Vector3d::UnitY(), 1e-12));
}

TEST(KittiRaw, GroundTruthFileReplacesOxtsPoses) {
  const auto drive = test::WriteSyntheticDrive(test::ScratchDir("gtfile"), 3);
  WriteText(drive / "ground_truth.txt",
            "# t x y z qx qy qz qw\n1293962400.000000007 1 2 3 0 0 0 1\n"
            "1293962400.100000007 1.5 2 3 0 0 0.7071067811865476 0.7071067811865476\n");
  const SensorLog log = ReadKittiRaw(drive.string());
  ASSERT_EQ(log.ground_truth.size(), 2u);
  EXPECT_EQ(log.ground_truth[1].t_ns, log.imu[1].t_ns);
  EXPECT_DOUBLE_EQ(log.ground_truth[1].p.x(), 1.5);
  EXPECT_NEAR(log.ground_truth[1].q.z(), std::sqrt(0.5), 1e-12);
  KittiReadOptions opt;
  opt.use_ground_truth_file = false;
  EXPECT_EQ(ReadKittiRaw(drive.string(), opt).ground_truth.size(), 3u);

  WriteText(drive / "ground_truth.txt", "1293962400.1 1 2 3 0 0 0 1\n1293962400.0 1 2 3 0 0 0 1\n");
  ExpectInputError([&] { ReadKittiRaw(drive.string()); }, drive / "ground_truth.txt", 2);
  WriteText(drive / "ground_truth.txt", "1293962400.1 1 2 3 0 0 1\n");
  ExpectInputError([&] { ReadKittiRaw(drive.string()); }, drive / "ground_truth.txt", 1);
}

TEST(KittiRaw, ExtractFlavourTextScansAndTrailingSlash) {
  const auto drive = test::WriteSyntheticDrive(test::ScratchDir("extract"), 2);
  std::filesystem::remove(drive / "velodyne_points" / "data" / test::FrameName(1, ".bin"));
  WriteText(drive / "velodyne_points" / "data" / test::FrameName(1, ".txt"),
            "1 2 3 0.5\n4 5 6 nan\n7 8 9 1\n");
  const SensorLog log = ReadKittiRaw(drive.string() + "/");
  ASSERT_EQ(log.scans.size(), 2u);
  const LidarScan scan = log.LoadScan(1);
  ASSERT_EQ(scan.points.size(), 2u);
  EXPECT_FLOAT_EQ(scan.points[1].z, 9.f);
  EXPECT_NE(log.extrinsics.T_b_l.p.norm(), 0.0);  // calib found in the parent despite the '/'
}

TEST(KittiRaw, MissingFolderOrFile) {
  const auto root = test::ScratchDir("missing");
  ExpectInputError([&] { ReadKittiRaw((root / "nope").string()); }, root / "nope", 0);

  auto drive = test::WriteSyntheticDrive(root / "a", 3);
  std::filesystem::remove_all(drive / "oxts");
  ExpectInputError([&] { ReadKittiRaw(drive.string()); }, drive / "oxts", 0);

  drive = test::WriteSyntheticDrive(root / "b", 3);
  std::filesystem::remove(drive / "oxts" / "timestamps.txt");
  ExpectInputError([&] { ReadKittiRaw(drive.string()); }, drive / "oxts" / "timestamps.txt", 0);

  drive = test::WriteSyntheticDrive(root / "c", 3);
  std::filesystem::remove(drive / "oxts" / "data" / test::FrameName(1, ".txt"));
  ExpectInputError([&] { ReadKittiRaw(drive.string()); }, drive / "oxts" / "timestamps.txt", 0);

  drive = test::WriteSyntheticDrive(root / "d", 3);
  std::filesystem::remove(drive.parent_path() / "calib_imu_to_velo.txt");
  ExpectInputError([&] { ReadKittiRaw(drive.string()); },
                   drive.parent_path() / "calib_imu_to_velo.txt", 0);

  drive = test::WriteSyntheticDrive(root / "e", 3);
  std::filesystem::remove(drive / "velodyne_points" / "timestamps.txt");
  ExpectInputError([&] { ReadKittiRaw(drive.string()); },
                   drive / "velodyne_points" / "timestamps.txt", 0);

  drive = test::WriteSyntheticDrive(root / "f", 3);
  WriteText(drive / "velodyne_points" / "data" / test::FrameName(7, ".bin"), "0123456789abcdef");
  ExpectInputError([&] { ReadKittiRaw(drive.string()); },
                   drive / "velodyne_points" / "timestamps.txt", 0);
}

TEST(KittiRaw, BinNotMultipleOf16IsReportedWhenLoaded) {
  const auto drive = test::WriteSyntheticDrive(test::ScratchDir("bin16"), 3);
  const auto bad = drive / "velodyne_points" / "data" / test::FrameName(1, ".bin");
  WriteText(bad, "0123456789abcdefXYZ");
  const SensorLog log = ReadKittiRaw(drive.string());
  EXPECT_NO_THROW(log.LoadScan(0));
  const std::string msg = ExpectInputError([&] { log.LoadScan(1); }, bad, 0);
  EXPECT_NE(msg.find("multiple of 16"), std::string::npos) << msg;
}

TEST(KittiRaw, OxtsWrongFieldCount) {
  const auto drive = test::WriteSyntheticDrive(test::ScratchDir("fields"), 3);
  const auto file = drive / "oxts" / "data" / test::FrameName(2, ".txt");
  WriteText(file, test::OxtsLine(49.0, 8.4, 0.1) + " 7\n");
  const std::string msg = ExpectInputError([&] { ReadKittiRaw(drive.string()); }, file, 1);
  EXPECT_NE(msg.find("31 fields"), std::string::npos) << msg;
  WriteText(file, "\n" + test::OxtsLine(49.0, 8.4, 0.1).substr(20) + "\n");
  ExpectInputError([&] { ReadKittiRaw(drive.string()); }, file, 2);
}

TEST(KittiRaw, OxtsFirstBadPacketIsReportedAcrossReaders) {
  // The packet files are read by several threads in chunks; with two bad files far apart the
  // error is still the first one's, every time, and the CRLF files in between read as LF ones.
  const auto drive = test::WriteSyntheticDrive(test::ScratchDir("readers"), 590);
  const auto data = drive / "oxts" / "data";
  WriteText(data / test::FrameName(5, ".txt"), test::OxtsLine(49.0, 8.4, 0.1) + "\r\n");
  WriteText(data / test::FrameName(550, ".txt"), "\n");
  const auto first = data / test::FrameName(300, ".txt");
  WriteText(first, test::OxtsLine(49.0, 8.4, 0.1) + " 7\n");
  for (int repeat = 0; repeat < 3; ++repeat) {
    ExpectInputError([&] { ReadKittiRaw(drive.string()); }, first, 1);
  }
  WriteText(first, test::OxtsLine(49.0, 8.4, 0.1));  // no newline at the end: still one packet
  ExpectInputError([&] { ReadKittiRaw(drive.string()); }, data / test::FrameName(550, ".txt"), 1);
}

TEST(KittiRaw, OxtsUnparsableNumber) {
  const auto drive = test::WriteSyntheticDrive(test::ScratchDir("number"), 3);
  const auto file = drive / "oxts" / "data" / test::FrameName(1, ".txt");
  std::string line = test::OxtsLine(49.0, 8.4, 0.1);
  line.replace(line.find(" 0.25 "), 6, " 0.2x5 ");
  WriteText(file, line + "\n");
  std::string msg = ExpectInputError([&] { ReadKittiRaw(drive.string()); }, file, 1);
  EXPECT_NE(msg.find("pos_accuracy"), std::string::npos) << msg;
  EXPECT_NE(msg.find("0.2x5"), std::string::npos) << msg;
  line = test::OxtsLine(49.0, 8.4, 0.1);
  line.replace(0, line.find(' '), "nan");
  WriteText(file, line + "\n");
  msg = ExpectInputError([&] { ReadKittiRaw(drive.string()); }, file, 1);
  EXPECT_NE(msg.find("lat"), std::string::npos) << msg;
  line = test::OxtsLine(49.0, 8.4, 0.1);
  line.replace(line.rfind(" 6"), 2, " 6.5");
  WriteText(file, line + "\n");
  msg = ExpectInputError([&] { ReadKittiRaw(drive.string()); }, file, 1);
  EXPECT_NE(msg.find("orimode"), std::string::npos) << msg;
}

TEST(KittiRaw, TimestampsGoingBackwards) {
  auto drive = test::WriteSyntheticDrive(test::ScratchDir("backwards"), 3);
  WriteText(drive / "oxts" / "timestamps.txt",
            "2011-01-02 10:00:00.2\n2011-01-02 10:00:00.3\n2011-01-02 10:00:00.1\n");
  ExpectInputError([&] { ReadKittiRaw(drive.string()); }, drive / "oxts" / "timestamps.txt", 3);

  drive = test::WriteSyntheticDrive(test::ScratchDir("backwards_velo"), 3);
  WriteText(drive / "velodyne_points" / "timestamps_end.txt",
            "2011-01-02 10:00:00.2\n2011-01-02 10:00:00.1\n2011-01-02 10:00:00.3\n");
  ExpectInputError([&] { ReadKittiRaw(drive.string()); },
                   drive / "velodyne_points" / "timestamps_end.txt", 2);

  // A sweep that ends before it starts.
  drive = test::WriteSyntheticDrive(test::ScratchDir("sweep"), 3);
  WriteText(drive / "velodyne_points" / "timestamps_end.txt",
            "2011-01-02 10:00:00.05\n2011-01-02 10:00:00.15\n2011-01-02 10:00:00.15\n");
  ExpectInputError([&] { ReadKittiRaw(drive.string()); },
                   drive / "velodyne_points" / "timestamps_end.txt", 3);
}

TEST(KittiRaw, BadCalibAndDataformat) {
  const auto drive = test::WriteSyntheticDrive(test::ScratchDir("calib"), 2);
  const auto calib = drive.parent_path() / "calib_imu_to_velo.txt";
  WriteText(calib, "calib_time: x\nR: 1 0 0 0 1 0 0 0\nT: 0 0 0\n");
  ExpectInputError([&] { ReadKittiRaw(drive.string()); }, calib, 2);
  WriteText(calib, "R: 1 0 0 0 1 0 0 0 1\nT: 0 zero 0\n");
  ExpectInputError([&] { ReadKittiRaw(drive.string()); }, calib, 2);
  WriteText(calib, "R: 2 0 0 0 1 0 0 0 1\nT: 0 0 0\n");
  ExpectInputError([&] { ReadKittiRaw(drive.string()); }, calib, 0);
  WriteText(calib, "R: 1 0 0 0 1 0 0 0 1\n");
  ExpectInputError([&] { ReadKittiRaw(drive.string()); }, calib, 0);
  WriteText(calib, "R: 1 0 0 0 1 0 0 0 1\nT: 0 0 0\n");
  EXPECT_NO_THROW(ReadKittiRaw(drive.string()));

  const auto fmt = drive / "oxts" / "dataformat.txt";
  WriteText(fmt, "lat: a\nlon: b\nyaw: c\n");
  ExpectInputError([&] { ReadKittiRaw(drive.string()); }, fmt, 3);
}

TEST(KittiRaw, GnssFolderReplacesOxtsFixes) {
  const auto drive = test::WriteSyntheticDrive(test::ScratchDir("gnssdir"), 4);
  WriteText(drive / "gnss" / "timestamps.txt", "2011-01-02 10:00:00.05\n2011-01-02 10:00:01.05\n");
  WriteText(drive / "gnss" / "data" / test::FrameName(0, ".txt"), "49.1 8.5 120 0.5 1.5 1\n");
  WriteText(drive / "gnss" / "data" / test::FrameName(1, ".txt"), "49.2 8.6 121 0.6 1.6 1\n");
  WriteText(drive / "gnss" / "antenna.txt", "p_b_a: 0.1 -0.2 1.3\n");
  // Comment lines after the 30 fields of dataformat.txt are allowed.
  std::string fmt;
  for (const char* f :
       {"lat",          "lon",     "alt",     "roll",    "pitch",   "yaw",    "vn", "ve",
        "vf",           "vl",      "vu",      "ax",      "ay",      "az",     "af", "al",
        "au",           "wx",      "wy",      "wz",      "wf",      "wl",     "wu", "pos_accuracy",
        "vel_accuracy", "navstat", "numsats", "posmode", "velmode", "orimode"}) {
    fmt += std::string(f) + ": something\n";
  }
  WriteText(drive / "oxts" / "dataformat.txt", fmt + "# a comment\n");
  const SensorLog log = ReadKittiRaw(drive.string());
  ASSERT_EQ(log.gnss.size(), 2u);
  EXPECT_EQ(log.gnss[1].t_ns, ParseKittiTimestamp("2011-01-02 10:00:01.05"));
  EXPECT_DOUBLE_EQ(log.gnss[1].lon_deg, 8.6);
  EXPECT_DOUBLE_EQ(log.gnss[1].cov_enu(1, 1), 0.36);
  EXPECT_DOUBLE_EQ(log.gnss[1].cov_enu(2, 2), 1.6 * 1.6);
  EXPECT_EQ(log.gnss[1].status, 1);
  EXPECT_TRUE(log.extrinsics.p_b_a.isApprox(Eigen::Vector3d(0.1, -0.2, 1.3)));
  EXPECT_EQ(log.imu.size(), 4u);

  WriteText(drive / "gnss" / "data" / test::FrameName(1, ".txt"), "49.2 8.6 121 0.6 1.6\n");
  ExpectInputError([&] { ReadKittiRaw(drive.string()); },
                   drive / "gnss" / "data" / test::FrameName(1, ".txt"), 1);
  WriteText(drive / "gnss" / "data" / test::FrameName(1, ".txt"), "49.2 8.6 121 0.6 1.6 1\n");
  WriteText(drive / "gnss" / "timestamps.txt", "2011-01-02 10:00:01.05\n2011-01-02 10:00:00.05\n");
  ExpectInputError([&] { ReadKittiRaw(drive.string()); }, drive / "gnss" / "timestamps.txt", 2);
  WriteText(drive / "gnss" / "timestamps.txt", "2011-01-02 10:00:01.05\n");
  ExpectInputError([&] { ReadKittiRaw(drive.string()); }, drive / "gnss" / "timestamps.txt", 0);
}

}  // namespace
}  // namespace fusemap
