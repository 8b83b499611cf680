// What `fusemap sim` writes: KITTI raw layout (counts, field counts, stamps, .bin sizes), the
// same bytes twice for a seed, and given trajectories (TUM, KITTI odometry poses) followed.
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>

#include "../support/temp_dir.h"
#include "fusemap/core/error.h"
#include "fusemap/core/so3.h"
#include "fusemap/sim/kitti_writer.h"
#include "fusemap/sim/pose_file.h"
#include "fusemap/sim/simulate.h"
#include "sim_test_util.h"
#include "test_support.h"

namespace fusemap::sim {
namespace {

namespace fs = std::filesystem;

fs::path Scratch(const std::string& name) {
  static const fs::path process_dir = fusemap::test::RemovedAtExit(
      fs::temp_directory_path() / ("fusemap_sim_test_" + std::to_string(getpid())));
  const fs::path p = process_dir / name;
  fs::remove_all(p);
  fs::create_directories(p);
  return p;
}

std::string ReadAll(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// Relative path -> contents of every file under root.
std::map<std::string, std::string> Tree(const fs::path& root) {
  std::map<std::string, std::string> m;
  for (const auto& e : fs::recursive_directory_iterator(root)) {
    if (e.is_regular_file()) m[fs::relative(e.path(), root).string()] = ReadAll(e.path());
  }
  return m;
}

size_t Lines(const fs::path& p) {
  std::ifstream in(p);
  size_t n = 0;
  std::string l;
  while (std::getline(in, l)) ++n;
  return n;
}

SimConfig Tiny(uint64_t seed) {
  SimConfig c = test::ShortDrive(seed);
  c.city.length_m = 150.0;
  c.lidar.beams = 16;
  c.lidar.azimuth_res_deg = 2.0;
  return c;
}

TEST(SimOutput, KittiRawLayout) {
  const fs::path out = Scratch("layout");
  const SimResult r = SimulateDrive(Tiny(1));
  const WriteSummary w = WriteKittiRaw(r, out.string());
  const fs::path drive = out / "2030_01_01" / "2030_01_01_drive_0001_extract";
  EXPECT_EQ(fs::path(w.drive_dir), drive);
  for (const char* f : {"calib_imu_to_velo.txt", "calib_velo_to_cam.txt", "calib_cam_to_cam.txt"}) {
    EXPECT_TRUE(fs::exists(out / "2030_01_01" / f)) << f;
  }
  EXPECT_TRUE(fs::exists(out / "ground_truth.txt"));
  EXPECT_TRUE(fs::exists(out / "sim.yaml"));
  EXPECT_EQ(ReadAll(out / "sim.yaml"), SimConfigToYaml(r.config));
  EXPECT_EQ(Lines(drive / "oxts" / "timestamps.txt"), r.imu.size());
  EXPECT_EQ(Lines(drive / "ground_truth.txt"), r.truth.size() + 1);  // + header comment
  EXPECT_EQ(Lines(drive / "gnss" / "timestamps.txt"), r.gnss.size());
  EXPECT_EQ(Lines(drive / "velodyne_points" / "timestamps_start.txt"), r.sweeps.size());
  EXPECT_EQ(Lines(drive / "velodyne_points" / "timestamps_end.txt"), r.sweeps.size());
  EXPECT_EQ(Lines(drive / "velodyne_points" / "timestamps.txt"), r.sweeps.size());
  // 30 fields per OXTS packet, 100 Hz stamps.
  std::istringstream pkt(ReadAll(drive / "oxts" / "data" / "0000000123.txt"));
  size_t fields = 0;
  std::string tok;
  while (pkt >> tok) ++fields;
  EXPECT_EQ(fields, 30u);
  std::ifstream ts(drive / "oxts" / "timestamps.txt");
  std::string l0, l1;
  std::getline(ts, l0);
  std::getline(ts, l1);
  EXPECT_EQ(l0, "2030-01-01 12:00:00.000000000");
  EXPECT_EQ(l1, "2030-01-01 12:00:00.010000000");
  EXPECT_EQ(KittiStamp(r.sweeps[0].t_ns), "2030-01-01 12:00:00.150000000");
  size_t points = 0;
  for (size_t k = 0; k < r.sweeps.size(); ++k) {
    char name[32];
    std::snprintf(name, sizeof(name), "%010zu.bin", k);
    const uintmax_t size = fs::file_size(drive / "velodyne_points" / "data" / name);
    EXPECT_EQ(size % 16, 0u);
    points += size / 16;
  }
  EXPECT_EQ(points, w.points);
  EXPECT_GT(points, 1000u);
  fs::remove_all(out);
}

TEST(SimOutput, SameBytesForTheSameSeed) {
  const fs::path a = Scratch("a"), b = Scratch("b"), c = Scratch("c");
  WriteKittiRaw(SimulateDrive(Tiny(5)), a.string());
  WriteKittiRaw(SimulateDrive(Tiny(5)), b.string());
  WriteKittiRaw(SimulateDrive(Tiny(6)), c.string());
  const auto ta = Tree(a), tb = Tree(b), tc = Tree(c);
  ASSERT_EQ(ta.size(), tb.size());
  EXPECT_TRUE(ta == tb);
  EXPECT_FALSE(ta == tc);
  for (const fs::path& p : {a, b, c}) fs::remove_all(p);
}

TEST(SimOutput, LookAlikeStreetsRepeatTheBlocks) {
  SimConfig c = Tiny(3);
  c.city.look_alike = true;
  c.lidar.enabled = false;
  const SimResult r = SimulateDrive(c);
  // Every block holds the same buildings: their sizes repeat block after block.
  std::map<std::pair<long, long>, int> sizes;
  for (const Primitive& p : r.world->primitives()) {
    if (p.material != Material::kBuilding) continue;
    ++sizes[{std::lround(p.half.x() * 1000), std::lround(p.half.y() * 1000)}];
  }
  int repeated = 0;
  for (const auto& kv : sizes) repeated += kv.second >= 4 ? 1 : 0;
  EXPECT_GE(repeated, static_cast<int>(sizes.size()) / 2);
}

TEST(SimTrajectoryFile, FollowsATumTrajectory) {
  // A city drive's own ground truth, given back as a TUM file, is followed to within millimetres.
  const fs::path out = Scratch("tum");
  SimConfig c = Tiny(2);
  c.lidar.enabled = false;
  const SimResult first = SimulateDrive(c);
  WriteKittiRaw(first, out.string());
  SimConfig f = c;
  f.trajectory.from_file.file = (out / "ground_truth.txt").string();
  f.trajectory.from_file.format = "tum";
  f.lidar.enabled = true;
  const SimResult second = SimulateDrive(f);
  ASSERT_EQ(second.truth.size(), first.truth.size());
  double max_dp = 0, max_dq = 0;
  for (size_t k = 0; k < first.truth.size(); ++k) {
    max_dp = std::max(max_dp, (second.truth[k].p - first.truth[k].p).norm());
    max_dq = std::max(max_dq, so3::LogQ(second.truth[k].q.conjugate() * first.truth[k].q).norm());
  }
  EXPECT_LT(max_dp, 5e-3);
  EXPECT_LT(max_dq, 1e-3);
  EXPECT_GT(second.world->primitives().size(), 20u);
  ASSERT_GT(second.sweeps.size(), 3u);
  EXPECT_GT(second.Sweep(2).scan.points.size(), 500u);
  fs::remove_all(out);
}

TEST(SimTrajectoryFile, FollowsKittiOdometryPoses) {
  FUSEMAP_REQUIRE_DATA("kitti/odometry/poses/00.txt");
  SimConfig c;
  c.lidar.enabled = false;
  c.trajectory.knot_s = 0.3;
  c.trajectory.from_file.file = (fusemap::test::DataDir() / "kitti/odometry/poses/00.txt").string();
  c.trajectory.from_file.format = "kitti-poses";
  c.trajectory.from_file.max_duration_s = 30.0;
  const SimResult r = SimulateDrive(c);
  const std::vector<MotionSample> given = ReadTrajectoryFile(c.trajectory.from_file, r.T_b_l);
  double max_dp = 0;
  for (const MotionSample& s : given) {
    if (s.t > r.trajectory->t_end()) break;
    max_dp = std::max(max_dp, (r.trajectory->Eval(s.t).p - s.p).norm());
  }
  EXPECT_LT(max_dp, 0.05);  // smoothed, within a few cm of the given poses
  EXPECT_NEAR(r.TrajTime(r.truth.back().t_ns), 30.0, 0.2);
  EXPECT_GT(r.route_length_m, 100.0);
}

TEST(SimTrajectoryFile, BadFilesNameTheFileAndLine) {
  const fs::path dir = Scratch("bad");
  const fs::path f = dir / "bad.txt";
  {
    std::ofstream o(f);
    o << "# t x y z qx qy qz qw\n0 0 0 0 0 0 0 1\n0.1 1 0 0 0 0 0 1\n0.2 2 0 zero 0 0 0 1\n";
  }
  FileTrajectoryConfig c;
  c.file = f.string();
  try {
    ReadTrajectoryFile(c, SE3());
    FAIL() << "no error";
  } catch (const InputError& e) {
    EXPECT_EQ(e.file(), f.string());
    EXPECT_EQ(e.line(), 4);
  }
  {
    std::ofstream o(f);
    o << "0 0 0 0 0 0 0 1\n0.2 1 0 0 0 0 0 1\n0.1 2 0 0 0 0 0 1\n0.3 3 0 0 0 0 0 1\n0.4 4 0 0 0 0 "
         "0 1\n";
  }
  try {
    ReadTrajectoryFile(c, SE3());
    FAIL() << "no error";
  } catch (const InputError& e) {
    EXPECT_EQ(e.line(), 3);  // time goes backwards
  }
  c.file = (dir / "missing.txt").string();
  EXPECT_THROW(ReadTrajectoryFile(c, SE3()), InputError);
  fs::remove_all(dir);
}

}  // namespace
}  // namespace fusemap::sim

namespace fusemap::sim {
namespace {

TEST(SimTrajectoryFile, FollowsAnOxtsDrive) {
  FUSEMAP_REQUIRE_DATA("kitti/2011_10_03/2011_10_03_drive_0027_sync/oxts");
  SimConfig c;
  c.lidar.enabled = false;
  c.trajectory.knot_s = 0.3;
  c.trajectory.from_file.file =
      (fusemap::test::DataDir() / "kitti/2011_10_03/2011_10_03_drive_0027_sync").string();
  c.trajectory.from_file.format = "oxts";
  c.trajectory.from_file.max_duration_s = 20.0;
  const SimResult r = SimulateDrive(c);
  const std::vector<MotionSample> given = ReadTrajectoryFile(c.trajectory.from_file, r.T_b_l);
  double max_dp = 0;
  for (const MotionSample& s : given) {
    max_dp = std::max(max_dp, (r.trajectory->Eval(s.t).p - s.p).norm());
  }
  EXPECT_LT(max_dp, 0.05);
  EXPECT_GT(r.route_length_m, 50.0);
}

}  // namespace
}  // namespace fusemap::sim
