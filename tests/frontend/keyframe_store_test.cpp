// The key-frame cloud store: clouds read back the same from memory and from the scratch folder,
// the resident bytes stay within the budget, and a folder that cannot be written or a damaged
// file gives an InputError naming the path. The odometry and the loop closer can leave their
// clouds to the store without changing results, and read its records in place.
#include "fusemap/frontend/keyframe_store.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <random>
#include <string>

#include "fusemap/core/error.h"
#include "fusemap/frontend/loop_closure.h"
#include "fusemap/frontend/odometry.h"
#include "fusemap/frontend/scan_context.h"
#include "fusemap/frontend/voxel.h"
#include "fusemap/io/kitti_velodyne.h"
#include "test_support.h"

namespace fusemap::frontend {
namespace {

namespace fs = std::filesystem;

// A scratch folder unique to this process and test, removed at the end.
class ScratchDir {
 public:
  explicit ScratchDir(const std::string& name)
      : path_(fs::temp_directory_path() /
              ("fusemap_kfstore_" + std::to_string(::getpid()) + "_" + name)) {
    fs::remove_all(path_);
  }
  ~ScratchDir() {
    std::error_code ec;
    fs::remove_all(path_, ec);
  }
  const fs::path& path() const { return path_; }

 private:
  fs::path path_;
};

std::vector<LidarPoint> RandomCloud(size_t n, uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(-50.f, 50.f);
  std::vector<LidarPoint> pts(n);
  for (auto& p : pts) {
    p.x = u(rng);
    p.y = u(rng);
    p.z = 0.1f * u(rng);
    p.intensity = 0.01f * (u(rng) + 50.f);
  }
  return pts;
}

// `b`: LidarPoints or the store's records; their x, y, z and intensity must be `a`'s.
template <class Points>
void ExpectSameXyzi(const std::vector<LidarPoint>& a, const Points& b) {
  ASSERT_EQ(a.size(), b.size());
  for (size_t i = 0; i < a.size(); ++i) {
    EXPECT_EQ(a[i].x, b[i].x);
    EXPECT_EQ(a[i].y, b[i].y);
    EXPECT_EQ(a[i].z, b[i].z);
    EXPECT_EQ(a[i].intensity, b[i].intensity);
  }
}

CloudPoints Records(const std::vector<LidarPoint>& points) {
  CloudPoints out;
  out.reserve(points.size());  // no slack, as the odometry makes them: kept without reallocation
  for (const LidarPoint& p : points) out.push_back({p.x, p.y, p.z, p.intensity});
  return out;
}

// A cloud handed over in the store's layout is kept as it is (the same buffer, not a copy), and
// downsampled in place it keeps exactly what the LidarPoint path keeps.
TEST(KeyFrameStore, RecordsAreMovedInAndSharedOut) {
  const std::vector<LidarPoint> cloud = RandomCloud(3000, 5);
  KeyFrameCloudStore plain;
  CloudPoints records = Records(cloud);
  const CloudPoint* buffer = records.data();
  plain.Put(0, std::move(records));
  const SharedCloud held = plain.Points(0);
  EXPECT_EQ(held->data(), buffer);
  EXPECT_EQ(plain.Points(0).get(), held.get());  // shared, not copied
  KeyFrameStoreOptions o;
  o.voxel = 2.0;
  KeyFrameCloudStore from_lidar(o), from_records(o);
  from_lidar.Put(1, cloud);
  from_records.Put(1, Records(cloud));
  ASSERT_LT(from_records.NumPoints(1), cloud.size());
  ExpectSameXyzi(from_lidar.Get(1), *from_records.Points(1));
  EXPECT_EQ(from_lidar.Bounds(1).min(), from_records.Bounds(1).min());
  EXPECT_EQ(from_lidar.Bounds(1).max(), from_records.Bounds(1).max());
}

// Loop closure's downsampling and Scan Context read the records in place: the same result as
// from their Vector3d copy.
TEST(KeyFrameStore, RecordsAndTheirVector3dCopyGiveTheSameDownsamplingAndDescriptor) {
  const CloudPoints records = Records(RandomCloud(20000, 9));
  std::vector<Eigen::Vector3d> xyz;
  for (const CloudPoint& p : records) xyz.push_back(p.xyz());
  EXPECT_EQ(VoxelDownsampleIndices(records, 0.7), VoxelDownsampleIndices(xyz, 0.7));
  EXPECT_EQ(VoxelDownsample(records, 0.7), VoxelDownsample(xyz, 0.7));
  const ScanContext a = MakeScanContext(records), b = MakeScanContext(xyz);
  EXPECT_EQ(a.grid, b.grid);
  EXPECT_EQ(a.ring_key, b.ring_key);
}

// A reader's cloud outlives the store's eviction of it, unchanged.
TEST(KeyFrameStore, AHeldCloudSurvivesEviction) {
  ScratchDir dir("held");
  KeyFrameStoreOptions o;
  o.scratch_dir = dir.path().string();
  o.memory_budget_bytes = 500 * 16;  // one cloud of 500 points
  KeyFrameCloudStore store(o);
  const std::vector<LidarPoint> first = RandomCloud(500, 21);
  store.Put(0, first);
  const SharedCloud held = store.Points(0);
  store.Put(1, RandomCloud(500, 22));  // evicts cloud 0
  EXPECT_EQ(store.stats().spilled_frames, 1u);
  ExpectSameXyzi(first, *held);
  ExpectSameXyzi(first, *store.Points(0));  // read back from its file
}

TEST(KeyFrameStore, InMemoryRoundTripKeepsXyziAndBounds) {
  KeyFrameCloudStore store;
  auto cloud = RandomCloud(1000, 1);
  cloud[3].dt_s = 0.05f;
  cloud[3].ring = 7;
  store.Put(4, cloud);
  const auto back = store.Get(4);
  ExpectSameXyzi(back, cloud);
  EXPECT_EQ(back[3].dt_s, 0.f);
  EXPECT_EQ(back[3].ring, 0);
  EXPECT_EQ(store.NumPoints(4), 1000u);
  const Eigen::AlignedBox3f& b = store.Bounds(4);
  for (const auto& p : cloud) EXPECT_TRUE(b.contains(Eigen::Vector3f(p.x, p.y, p.z)));
  EXPECT_EQ(store.stats().spilled_frames, 0u);
  EXPECT_THROW(store.Put(4, cloud), Error);
  EXPECT_THROW(store.Get(5), Error);
}

TEST(KeyFrameStore, VoxelDownsamplesOnPut) {
  KeyFrameStoreOptions o;
  o.voxel = 10.0;
  KeyFrameCloudStore store(o);
  store.Put(0, RandomCloud(20000, 2));
  // 10 x 10 x 2 voxels of 10 m cover the cloud (z in [-5, 5]).
  EXPECT_LE(store.NumPoints(0), 200u);
  EXPECT_GE(store.NumPoints(0), 190u);
}

TEST(KeyFrameStore, SpillsBeyondTheBudgetAndReadsBack) {
  ScratchDir dir("spill");
  KeyFrameStoreOptions o;
  o.scratch_dir = dir.path().string();
  o.memory_budget_bytes = 3 * 500 * 16;  // three clouds of 500 points
  std::vector<std::vector<LidarPoint>> clouds;
  {
    KeyFrameCloudStore store(o);
    for (int k = 0; k < 10; ++k) {
      clouds.push_back(RandomCloud(500, 10 + k));
      store.Put(k, clouds.back());
      EXPECT_LE(store.stats().resident_bytes, o.memory_budget_bytes);
    }
    EXPECT_EQ(store.stats().resident_frames, 3u);
    EXPECT_EQ(store.stats().spilled_frames, 7u);
    EXPECT_TRUE(fs::exists(store.FilePath(0)));
    EXPECT_EQ(fs::file_size(store.FilePath(0)), 16u + 500u * 16u);
    // Every cloud, in any order, reads back unchanged; the budget holds throughout.
    for (int k : {0, 9, 3, 3, 7, 1}) {
      ExpectSameXyzi(store.Get(k), clouds[static_cast<size_t>(k)]);
      EXPECT_LE(store.stats().resident_bytes, o.memory_budget_bytes);
    }
    EXPECT_GE(store.stats().loads, 4u);
    EXPECT_LE(store.stats().peak_resident_bytes, o.memory_budget_bytes + 500u * 16u);
    const auto xyz = store.GetXyz(2);
    ASSERT_EQ(xyz.size(), 500u);
    EXPECT_EQ(xyz[17].x(), static_cast<double>(clouds[2][17].x));
  }
  // The store removes its files and the folder it created.
  EXPECT_FALSE(fs::exists(dir.path()));
}

TEST(KeyFrameStore, ACloudLargerThanTheBudgetStaysUntilTheNext) {
  ScratchDir dir("large");
  KeyFrameStoreOptions o;
  o.scratch_dir = dir.path().string();
  o.memory_budget_bytes = 100 * 16;
  KeyFrameCloudStore store(o);
  const auto big = RandomCloud(1000, 3);
  store.Put(0, big);
  EXPECT_EQ(store.stats().resident_frames, 1u);
  store.Put(1, RandomCloud(1000, 4));
  EXPECT_EQ(store.stats().resident_frames, 1u);
  ExpectSameXyzi(store.Get(0), big);
}

TEST(KeyFrameStore, UnwritableScratchFolderIsAnInputErrorNamingIt) {
  ScratchDir dir("unwritable");
  fs::create_directories(dir.path());
  const fs::path file = dir.path() / "a_file";
  std::ofstream(file) << "not a folder";
  KeyFrameStoreOptions o;
  o.scratch_dir = (file / "scratch").string();
  try {
    KeyFrameCloudStore store(o);
    FAIL() << "no error for a scratch folder below a file";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find(o.scratch_dir), std::string::npos) << e.what();
  }
  o.voxel = -1.0;
  EXPECT_THROW(KeyFrameCloudStore{o}, ConfigError);
}

TEST(KeyFrameStore, TruncatedOrForeignFileIsAnInputErrorNamingIt) {
  ScratchDir dir("truncated");
  KeyFrameStoreOptions o;
  o.scratch_dir = dir.path().string();
  o.memory_budget_bytes = 1;
  KeyFrameCloudStore store(o);
  store.Put(0, RandomCloud(200, 5));
  store.Put(1, RandomCloud(200, 6));
  store.Put(2, RandomCloud(200, 7));  // 0 and 1 are on disk only now
  fs::resize_file(store.FilePath(0), 16 + 150 * 16 + 5);
  try {
    store.Get(0);
    FAIL() << "no error for a truncated file";
  } catch (const InputError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find(store.FilePath(0)), std::string::npos) << what;
    EXPECT_NE(what.find("truncated"), std::string::npos) << what;
  }
  std::ofstream(store.FilePath(1), std::ios::binary | std::ios::trunc)
      << "PCD garbage, long enough";
  try {
    store.Get(1);
    FAIL() << "no error for a foreign file";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find(store.FilePath(1)), std::string::npos) << e.what();
  }
  fs::remove(store.FilePath(0));
  EXPECT_THROW(store.Get(0), InputError);
}

// A street-like scene: ground, two facades with recesses, and poles (lidar frame of a pose at x).
LidarScan StreetScan(int64_t t_ns, double x, uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  LidarScan s;
  s.t_ns = s.t_start_ns = s.t_end_ns = t_ns;
  auto add = [&](double px, double py, double pz) {
    LidarPoint p;
    p.x = static_cast<float>(px - x);
    p.y = static_cast<float>(py);
    p.z = static_cast<float>(pz);
    s.points.push_back(p);
  };
  for (int i = 0; i < 8000; ++i) {
    const double px = x - 40.0 + 80.0 * u(rng);
    add(px, -10.0 + 20.0 * u(rng), -1.8);
    const double fx = x - 40.0 + 80.0 * u(rng);
    // Facades with a recess every 7 m, so the street is not translation-invariant.
    const double depth = std::fmod(std::abs(fx) + 100.0, 7.0) < 2.0 ? 1.0 : 0.0;
    add(fx, 8.0 + depth, -1.8 + 10.0 * u(rng));
    add(fx, -8.0 - depth, -1.8 + 10.0 * u(rng));
    const double pole = 5.0 * std::floor((x - 40.0 + 80.0 * u(rng)) / 5.0);
    const double a = 2.0 * M_PI * u(rng);
    add(pole + 0.2 * std::cos(a), 6.0 + 0.2 * std::sin(a), -1.8 + 5.0 * u(rng));
  }
  return s;
}

TEST(KeyFrameStore, OdometryWithoutOldKeyFramePointsGivesTheSamePoses) {
  OdometryOptions a;
  a.min_range = 0.5;
  a.keyframe_distance = 1.0;
  OdometryOptions b = a;
  b.keep_keyframe_points = false;
  LidarOdometry keep(a), release(b);
  KeyFrameCloudStore store;
  for (int i = 0; i < 12; ++i) {
    const LidarScan scan = StreetScan(1'000'000'000 + i * 100'000'000LL, 0.5 * i, 100 + i);
    const OdometryStep sa = keep.Process(scan);
    const OdometryStep sb = release.Process(scan);
    ASSERT_EQ(sa.keyframe, sb.keyframe) << "scan " << i;
    EXPECT_EQ((sa.T_w_l.p - sb.T_w_l.p).norm(), 0.0) << "scan " << i;
    // The step hands out the points it made (none from the keeping odometry's steps).
    EXPECT_TRUE(sa.keyframe_points.empty()) << "scan " << i;
    EXPECT_EQ(sb.keyframe_points.empty(), !sb.keyframe) << "scan " << i;
    if (sb.keyframe) store.Put(sb.keyframe_id, CloudPoints(sb.keyframe_points));
  }
  ASSERT_GE(keep.keyframes().size(), 3u);
  ASSERT_EQ(keep.keyframes().size(), release.keyframes().size());
  for (size_t k = 0; k < keep.keyframes().size(); ++k) {
    EXPECT_TRUE(release.keyframes()[k].points.empty()) << "key frame " << k;
    ExpectSameXyzi(store.Get(static_cast<int>(k)), keep.keyframes()[k].points);
  }
}

TEST(KeyFrameStore, LoopCloserWithACloudSourceFindsTheSameLoop) {
  constexpr const char* kScans = "kitti/2011_09_26/2011_09_26_drive_0048_sync/velodyne_points/data";
  FUSEMAP_REQUIRE_DATA(kScans);
  auto load = [&](int i) {
    char name[32];
    std::snprintf(name, sizeof name, "/%010d.bin", i);
    std::vector<LidarPoint> out;
    for (const LidarPoint& p : ReadVelodyneBin((test::DataDir() / kScans).string() + name).points) {
      if (Eigen::Vector3d(p.x, p.y, p.z).norm() > 3.0) out.push_back(p);
    }
    return out;
  };
  ScratchDir dir("loop");
  KeyFrameStoreOptions so;
  so.scratch_dir = dir.path().string();
  so.memory_budget_bytes = 1;  // every old cloud comes back from disk
  so.voxel = 0.3;
  KeyFrameCloudStore store(so);
  LoopCloser plain, sourced;
  sourced.SetCloudSource([&](int id) { return store.Points(id); });
  // Key frames 10 m apart along a line (scans 0, 5, 10, ...), then scan 0 again after 100 m,
  // seen from 1 m / 0.1 rad away, with an estimate 2 m and 3 deg off.
  const SE3 T_true(Eigen::Quaterniond(Eigen::AngleAxisd(0.1, Eigen::Vector3d::UnitZ())),
                   Eigen::Vector3d(1.0, -0.5, 0.0));
  std::vector<SE3> poses;
  for (int i = 0; i <= 8; ++i) {
    std::vector<LidarPoint> pts = load(i < 8 ? 2 * i : 0);
    if (i == 8) {
      const SE3 T_inv = T_true.Inverse();
      for (LidarPoint& p : pts) {
        const Eigen::Vector3d q = T_inv * Eigen::Vector3d(p.x, p.y, p.z);
        p.x = static_cast<float>(q.x());
        p.y = static_cast<float>(q.y());
        p.z = static_cast<float>(q.z());
      }
    }
    store.Put(i, pts);
    const std::vector<Eigen::Vector3d> xyz = store.GetXyz(i);
    plain.AddKeyFrame(i, xyz, i < 8 ? 10.0 * i : 100.0);
    sourced.AddKeyFrame(i, *store.Points(i), i < 8 ? 10.0 * i : 100.0);  // the records, in place
    poses.push_back(
        SE3(Eigen::Quaterniond::Identity(), Eigen::Vector3d(0, i == 0 ? 0 : 40.0 + 10.0 * i, 0)));
  }
  poses[8] = T_true * SE3(Eigen::Quaterniond(Eigen::AngleAxisd(0.05, Eigen::Vector3d::UnitZ())),
                          Eigen::Vector3d(2.0, 0.0, 0.0));
  const auto a = plain.Detect(8, poses);
  const auto b = sourced.Detect(8, poses);
  const LoopStats& st = plain.stats();
  ASSERT_EQ(a.size(), 1u) << "candidates " << st.candidates << ", rejected: registration "
                          << st.rejected_registration << ", fitness " << st.rejected_fitness
                          << ", overlap " << st.rejected_overlap << ", drift " << st.rejected_drift;
  ASSERT_EQ(b.size(), 1u);
  EXPECT_EQ(a[0].from, 0);
  EXPECT_EQ(b[0].from, 0);
  EXPECT_EQ((a[0].T_from_to.p - b[0].T_from_to.p).norm(), 0.0);
  EXPECT_EQ(a[0].fitness, b[0].fitness);
  EXPECT_LT((T_true.Inverse() * b[0].T_from_to).p.norm(), 0.05);
  EXPECT_GT(store.stats().loads, 0u);
  EXPECT_THROW(sourced.SetCloudSource(nullptr), Error);
}

}  // namespace
}  // namespace fusemap::frontend
