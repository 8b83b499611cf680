// Scan folders and KITTI odometry sequence folders: which files are scans and in what order, where
// the stamps come from (times.txt or numeric names, seconds or nanoseconds), the ground truth of a
// sequence carried into the lidar frame, and one clear error naming the file for bad input.
#include "fusemap/io/scan_folder.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <sstream>

#include "../support/temp_dir.h"
#include "fusemap/core/error.h"
#include "fusemap/io/kitti_sequence.h"
#include "fusemap/io/pcd.h"
#include "fusemap/io/ply.h"

namespace fusemap {
namespace {

namespace fs = std::filesystem;

void WriteFile(const fs::path& p, const std::string& text) {
  fs::create_directories(p.parent_path());
  std::ofstream(p) << text;
}

// A scan of n points whose first point's x is `tag`, so the order of loading is visible.
std::vector<LidarPoint> Points(float tag, int n = 4) {
  std::vector<LidarPoint> pts(static_cast<size_t>(n));
  for (int i = 0; i < n; ++i) {
    pts[static_cast<size_t>(i)].x = i == 0 ? tag : 1.0f + static_cast<float>(i);
    pts[static_cast<size_t>(i)].y = 2.0f;
    pts[static_cast<size_t>(i)].z = 0.5f;
  }
  return pts;
}

void WriteBin(const fs::path& p, float tag) {
  fs::create_directories(p.parent_path());
  std::ofstream out(p, std::ios::binary);
  for (const LidarPoint& q : Points(tag)) {
    const float r[4] = {q.x, q.y, q.z, q.intensity};
    out.write(reinterpret_cast<const char*>(r), sizeof(r));
  }
}

// Expects `f` to throw InputError naming `file` (and `line` when > 0), with `text` in it.
template <class F>
void ExpectInputError(F&& f, const fs::path& file, int line, const std::string& text) {
  try {
    f();
    ADD_FAILURE() << "no InputError";
  } catch (const InputError& e) {
    EXPECT_EQ(fs::path(e.file()).lexically_normal(), file.lexically_normal()) << e.what();
    if (line > 0) {
      EXPECT_EQ(e.line(), line) << e.what();
    }
    EXPECT_NE(std::string(e.what()).find(text), std::string::npos) << e.what();
  }
}

TEST(ScanFolder, TimesTxtStampsTheScansInFileNameOrder) {
  const fs::path d = test::TempDir("fusemap_scan_folder_test", "times");
  // Written out of order; names are not numbers, so byte order of the names decides.
  fs::create_directories(d / "Scans");
  WritePcdBinary((d / "Scans" / "scan_b.pcd").string(), Points(2));
  WritePcdBinary((d / "Scans" / "scan_a.pcd").string(), Points(1));
  WritePcdBinary((d / "Scans" / "scan_c.pcd").string(), Points(3));
  WriteFile(d / "times.txt", "1577836980.0991046\n1577836987.398\n\n1577836987.8\n");
  const SensorLog log = ReadScanFolder(d.string());
  ASSERT_EQ(log.scans.size(), 3u);
  EXPECT_EQ(log.scans[0].t_ns, 1577836980099104600LL);
  EXPECT_EQ(log.scans[1].t_ns, 1577836987398000000LL);
  EXPECT_EQ(log.scans[2].t_ns, 1577836987800000000LL);
  for (size_t i = 0; i < 3; ++i) {
    const LidarScan s = log.LoadScan(i);
    EXPECT_FLOAT_EQ(s.points.at(0).x, static_cast<float>(i + 1));
    EXPECT_EQ(s.t_ns, log.scans[i].t_ns);
    EXPECT_FALSE(s.has_point_times);
  }
  EXPECT_TRUE(log.ground_truth.empty());
  EXPECT_TRUE(log.imu.empty());
}

TEST(ScanFolder, NumericNamesAreSecondsInValueOrder) {
  const fs::path d = test::TempDir("fusemap_scan_folder_test", "names_s");
  WriteBin(d / "velodyne" / "10.5.bin", 3);
  WriteBin(d / "velodyne" / "2.bin", 1);
  WriteBin(d / "velodyne" / "9.25.bin", 2);
  const SensorLog log = ReadScanFolder(d.string());
  ASSERT_EQ(log.scans.size(), 3u);
  EXPECT_EQ(log.scans[0].t_ns, 2000000000LL);  // by value: 2 < 9.25 < 10.5
  EXPECT_EQ(log.scans[1].t_ns, 9250000000LL);
  EXPECT_EQ(log.scans[2].t_ns, 10500000000LL);
  EXPECT_FLOAT_EQ(log.LoadScan(2).points.at(0).x, 3.0f);
}

TEST(ScanFolder, IntegerNamesAbove1e12AreNanoseconds) {
  const fs::path d = test::TempDir("fusemap_scan_folder_test", "names_ns");
  WritePlyBinary((d / "1577836987398208400.ply").string(), Points(2));
  WritePlyBinary((d / "1577836980099104600.ply").string(), Points(1));
  const SensorLog log = ReadScanFolder(d.string());
  ASSERT_EQ(log.scans.size(), 2u);
  EXPECT_EQ(log.scans[0].t_ns, 1577836980099104600LL);
  EXPECT_EQ(log.scans[1].t_ns, 1577836987398208400LL);
  EXPECT_FLOAT_EQ(log.LoadScan(0).points.at(0).x, 1.0f);
  // Up to 1e12 they are seconds (leading zeros allowed); just above, nanoseconds.
  const fs::path e = test::TempDir("fusemap_scan_folder_test", "names_small");
  WriteBin(e / "000000000042.bin", 1);
  WriteBin(e / "1000000000001.bin", 2);
  const SensorLog small = ReadScanFolder(e.string());
  EXPECT_EQ(small.scans[0].t_ns, 42000000000LL);
  EXPECT_EQ(small.scans[1].t_ns, 1000000000001LL);  // 1000 s
  // Seconds beyond what nanoseconds hold (int64: 9.2e9 s) are an error naming the file.
  const fs::path f = test::TempDir("fusemap_scan_folder_test", "names_huge");
  WriteBin(f / "999999999999.bin", 1);
  ExpectInputError([&] { ReadScanFolder(f.string()); }, f / "999999999999.bin", 0, "too large");
}

TEST(ScanFolder, TimesTxtWinsOverNumericNames) {
  const fs::path d = test::TempDir("fusemap_scan_folder_test", "times_over_names");
  WriteBin(d / "scans" / "000000.bin", 1);
  WriteBin(d / "scans" / "000001.bin", 2);
  WriteFile(d / "times.txt", "100.0\n100.5\n");
  const SensorLog log = ReadScanFolder(d.string());
  EXPECT_EQ(log.scans[0].t_ns, 100000000000LL);
  EXPECT_EQ(log.scans[1].t_ns, 100500000000LL);
}

TEST(ScanFolder, FolderWithoutScansNamesIt) {
  const fs::path d = test::TempDir("fusemap_scan_folder_test", "empty");
  WriteFile(d / "times.txt", "1.0\n");
  WriteFile(d / "Scans" / "readme.txt", "no scans\n");
  ExpectInputError([&] { ReadScanFolder(d.string()); }, d, 0, "no scan files");
}

TEST(ScanFolder, FewerStampsThanScansNamesTimesTxt) {
  const fs::path d = test::TempDir("fusemap_scan_folder_test", "few_stamps");
  for (int i = 0; i < 3; ++i) WriteBin(d / "Scans" / ("00000" + std::to_string(i) + ".bin"), 1);
  WriteFile(d / "times.txt", "1.0\n2.0\n");
  ExpectInputError([&] { ReadScanFolder(d.string()); }, d / "times.txt", 0,
                   "has 2 stamps for 3 scans");
}

TEST(ScanFolder, MixedFormatsNameTheFolder) {
  const fs::path d = test::TempDir("fusemap_scan_folder_test", "mixed");
  WriteBin(d / "Scans" / "0.bin", 1);
  WritePcdBinary((d / "Scans" / "1.pcd").string(), Points(2));
  ExpectInputError([&] { ReadScanFolder(d.string()); }, d / "Scans", 0, "mixed scan formats");
}

TEST(ScanFolder, MalformedAndNonIncreasingStampsNameTheLine) {
  const fs::path d = test::TempDir("fusemap_scan_folder_test", "bad_times");
  for (int i = 0; i < 3; ++i) WriteBin(d / "Scans" / (std::to_string(i) + ".bin"), 1);
  WriteFile(d / "times.txt", "1.0\n\n2.0x\n3.0\n");
  ExpectInputError([&] { ReadScanFolder(d.string()); }, d / "times.txt", 3, "2.0x");
  WriteFile(d / "times.txt", "1.0 2.0\n2.0\n3.0\n");
  ExpectInputError([&] { ReadScanFolder(d.string()); }, d / "times.txt", 1, "one time");
  WriteFile(d / "times.txt", "1.0\n2.0\n2.0\n");
  ExpectInputError([&] { ReadScanFolder(d.string()); }, d / "times.txt", 3, "not after");
}

TEST(ScanFolder, NamesThatAreNotStampsNeedTimesTxt) {
  const fs::path d = test::TempDir("fusemap_scan_folder_test", "no_stamps");
  WriteBin(d / "a.bin", 1);
  WriteBin(d / "b.bin", 2);
  ExpectInputError([&] { ReadScanFolder(d.string()); }, d / "a.bin", 0, "no times.txt");
  const fs::path e = test::TempDir("fusemap_scan_folder_test", "same_stamp");
  WriteBin(e / "1.bin", 1);
  WriteBin(e / "1.0.bin", 2);  // the same second twice
  try {
    ReadScanFolder(e.string());
    ADD_FAILURE() << "no InputError";
  } catch (const InputError& ex) {
    EXPECT_NE(std::string(ex.what()).find("not after"), std::string::npos) << ex.what();
  }
}

TEST(ScanFolder, UnreadableScanNamesItsFileWhenLoaded) {
  const fs::path d = test::TempDir("fusemap_scan_folder_test", "bad_scan");
  WriteBin(d / "1.bin", 1);
  WriteFile(d / "2.bin", "12345");  // not a multiple of 16 bytes
  const SensorLog log = ReadScanFolder(d.string());
  ExpectInputError([&] { log.LoadScan(1); }, d / "2.bin", 0, "multiple of 16");
}

// ---- KITTI odometry sequence folder ---------------------------------------------------------

SE3 Pose(double yaw, const Eigen::Vector3d& p) {
  return SE3(Eigen::Quaterniond(Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ())), p);
}

std::string Row3x4(const SE3& T) {
  const Eigen::Matrix4d M = T.Matrix();
  std::ostringstream s;
  s.precision(17);
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 4; ++c) s << (r || c ? " " : "") << M(r, c);
  }
  return s.str();
}

TEST(KittiSequence, GroundTruthIsCarriedIntoTheLidarFrame) {
  const fs::path root = test::TempDir("fusemap_scan_folder_test", "kitti_seq");
  const fs::path seq = root / "sequences" / "07";
  for (int i = 0; i < 3; ++i)
    WriteBin(seq / "velodyne" / ("00000" + std::to_string(i) + ".bin"), 1);
  WriteFile(seq / "times.txt", "0.000000e+00\n1.036000e-01\n2.073000e-01\n");
  // KITTI's usual Tr: x_cam = -y_velo, y_cam = -z_velo, z_cam = x_velo, plus a lever arm.
  Eigen::Matrix3d R;
  R << 0, -1, 0, 0, 0, -1, 1, 0, 0;
  const SE3 Tr(Eigen::Quaterniond(R), Eigen::Vector3d(0.01, -0.07, -0.27));
  WriteFile(seq / "calib.txt", "P0: 1 0 0 0 0 1 0 0 0 0 1 0\nTr: " + Row3x4(Tr) + "\n");
  const std::vector<SE3> T_l0_lk = {SE3(), Pose(0.1, {1.0, 0.2, 0.0}), Pose(0.2, {2.0, 0.5, 0.1})};
  std::string poses;
  for (const SE3& T : T_l0_lk) poses += Row3x4(Tr * T * Tr.Inverse()) + "\n";  // cam0 poses
  WriteFile(root / "poses" / "07.txt", poses);

  const SensorLog log = ReadKittiOdometrySequence(seq.string());
  ASSERT_EQ(log.scans.size(), 3u);
  EXPECT_EQ(log.scans[1].t_ns, 103600000LL);
  ASSERT_EQ(log.ground_truth.size(), 3u);
  for (size_t k = 0; k < 3; ++k) {
    EXPECT_EQ(log.ground_truth[k].t_ns, log.scans[k].t_ns);
    EXPECT_LT((log.ground_truth[k].p - T_l0_lk[k].p).norm(), 1e-9) << k;
    EXPECT_LT(log.ground_truth[k].q.angularDistance(T_l0_lk[k].q), 1e-9) << k;
  }
  EXPECT_EQ(log.extrinsics.T_b_l.p.norm(), 0.0);  // the body frame is the lidar frame

  // A poses file of the wrong length names itself.
  WriteFile(root / "poses" / "07.txt", Row3x4(SE3()) + "\n");
  ExpectInputError([&] { ReadKittiOdometrySequence(seq.string()); }, root / "poses" / "07.txt", 0,
                   "1 poses for 3 sweeps");
  // Without poses the sequence still reads, without ground truth.
  fs::remove(root / "poses" / "07.txt");
  EXPECT_TRUE(ReadKittiOdometrySequence(seq.string()).ground_truth.empty());
  // A calib.txt without Tr names itself.
  WriteFile(seq / "calib.txt", "P0: 1 0 0 0 0 1 0 0 0 0 1 0\n");
  ExpectInputError([&] { ReadKittiOdometrySequence(seq.string()); }, seq / "calib.txt", 0, "Tr");
}

// Found writing fuzz_kitti_sequence: a Tr translated by 1.7e308 and a pose by -1.7e308 (finite, a
// rotation each) gave an infinite lidar-frame ground truth (Tr^-1 * T * Tr adds the two).
TEST(KittiSequence, GroundTruthBeyondDoubleRangeNamesThePosesFile) {
  const fs::path root = test::TempDir("fusemap_scan_folder_test", "kitti_seq_overflow");
  const fs::path seq = root / "sequences" / "00";
  WriteBin(seq / "velodyne" / "000000.bin", 1);
  WriteFile(seq / "times.txt", "0\n");
  WriteFile(seq / "calib.txt", "Tr: 1 0 0 1.7e308 0 1 0 0 0 0 1 0\n");
  WriteFile(root / "poses" / "00.txt", "1 0 0 -1.7e308 0 1 0 0 0 0 1 0\n");
  ExpectInputError([&] { ReadKittiOdometrySequence(seq.string()); }, root / "poses" / "00.txt", 0,
                   "pose 1 carried into the lidar frame by calib.txt's Tr is not finite");
  // The same pose with a small lever arm reads.
  WriteFile(seq / "calib.txt", "Tr: 1 0 0 0.5 0 1 0 0 0 0 1 0\n");
  const SensorLog log = ReadKittiOdometrySequence(seq.string());
  ASSERT_EQ(log.ground_truth.size(), 1u);
  EXPECT_EQ(log.ground_truth[0].p.x(), -1.7e308);
}

}  // namespace
}  // namespace fusemap
