// What grows with the length of a drive, measured:
//   scale_audit drive LENGTH_M [BEAMS AZIMUTH_DEG [store]]
//       a simulated city drive (in memory, no files) through LidarOdometry and LoopCloser:
//       bytes per key frame held by each, local-map voxels, front-end time and RSS per tenth;
//       `store`: the clouds go to a KeyFrameCloudStore (64 MiB budget) instead
//   scale_audit loops
//       LoopCloser::Detect cost per query against 1000 .. 45000 key frames (no verification)
//   scale_audit log DRIVE_DIR
//       what ReadKittiRaw holds in memory for a drive: counts, bytes, read time
//   scale_audit store
//       KeyFrameCloudStore put / get throughput in memory and through the scratch folder
// Figures only; nothing is asserted.
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <memory>
#include <random>
#include <string>

#include "fusemap/frontend/keyframe_store.h"
#include "fusemap/frontend/loop_closure.h"
#include "fusemap/frontend/odometry.h"
#include "fusemap/frontend/voxel.h"
#include "fusemap/io/kitti_raw.h"
#include "fusemap/io/tiled_map.h"
#include "fusemap/sim/simulate.h"

using namespace fusemap;
using Clock = std::chrono::steady_clock;

namespace {

double Since(Clock::time_point t) {
  return std::chrono::duration<double>(Clock::now() - t).count();
}

// CPU time of this thread [s]: less disturbed than wall time on a shared machine.
double ThreadCpu() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

// VmRSS and VmHWM of this process [MiB].
std::pair<double, double> RssMiB() {
  std::ifstream in("/proc/self/status");
  std::string key;
  double rss = 0, hwm = 0;
  while (in >> key) {
    double v = 0;
    if (key == "VmRSS:" && in >> v) rss = v / 1024.0;
    if (key == "VmHWM:" && in >> v) hwm = v / 1024.0;
  }
  return {rss, hwm};
}

int Drive(double length_m, int beams, double az_deg, bool use_store) {
  sim::SimConfig config;
  config.city.length_m = length_m;
  config.lidar.beams = beams;
  config.lidar.azimuth_res_deg = az_deg;
  const sim::SimResult r = sim::SimulateDrive(config);
  const size_t n = r.sweeps.size();
  std::printf("simulated city: %zu sweeps, route %.0f m, %d beams at %.2f deg; IMU %zu samples\n",
              n, r.route_length_m, beams, az_deg, r.imu.size());
  frontend::OdometryOptions oo;
  oo.keep_keyframe_points = !use_store;
  frontend::LidarOdometry odo(oo);
  frontend::LoopCloser closer;
  // With the store: old key-frame clouds only there (64 MiB in memory, the rest on disk).
  frontend::KeyFrameStoreOptions so;
  so.scratch_dir = (std::filesystem::temp_directory_path() /
                    ("fusemap_scale_audit_" + std::to_string(::getpid())))
                       .string();
  so.memory_budget_bytes = size_t{64} << 20;
  std::unique_ptr<frontend::KeyFrameCloudStore> store;
  if (use_store) {
    store = std::make_unique<frontend::KeyFrameCloudStore>(so);
    closer.SetCloudSource([&store](int id) { return store->Points(id); });
  }
  std::printf("mode: %s\n", use_store ? "clouds in a KeyFrameCloudStore (64 MiB, spilled beyond)"
                                      : "clouds kept by the odometry and the loop closer");
  const auto [rss0, hwm0] = RssMiB();
  std::printf("RSS after simulating (truth, IMU, world): %.0f MiB\n", rss0);
  size_t kf_bytes = 0, closer_bytes = 0, kf_points = 0, scan_points = 0;
  double t_front = 0.0, t_loop = 0.0, path = 0.0;
  Eigen::Vector3d last = Eigen::Vector3d::Zero();
  std::vector<SE3> est;
  std::printf("%6s %6s %10s %10s %10s %9s %9s %9s\n", "tenth", "kf", "odo_ms/scn", "loop_ms/kf",
              "map_vox", "kf_MiB", "lc_MiB", "RSS_MiB");
  size_t tenth_kf = 0;
  double tenth_front = 0.0, tenth_loop = 0.0;
  for (size_t k = 0; k < n; ++k) {
    const sim::SimulatedScan sw = r.Sweep(k);
    scan_points += sw.scan.points.size();
    auto t0 = Clock::now();
    const frontend::OdometryStep step = odo.Process(sw.scan);
    const double dt = Since(t0);
    t_front += dt;
    tenth_front += dt;
    if (step.keyframe) {
      const frontend::KeyFrame& kf = odo.keyframes().back();
      // With the store the odometry keeps none: the step hands them out.
      const frontend::CloudPoints& points = store ? step.keyframe_points : kf.points;
      kf_points += points.size();
      if (store) {
        store->Put(kf.id, frontend::CloudPoints(points));
        kf_bytes =
            store->stats().resident_bytes + odo.keyframes().size() * sizeof(frontend::KeyFrame);
      } else {
        kf_bytes +=
            kf.points.capacity() * sizeof(frontend::CloudPoint) + sizeof(frontend::KeyFrame);
      }
      std::vector<Eigen::Vector3d> pts;
      for (const auto& p : points) pts.emplace_back(p.x, p.y, p.z);
      // What LoopCloser keeps per key frame: points at 0.2 m, source at 1 m, the descriptor.
      closer_bytes += (store ? 0
                             : (frontend::VoxelDownsample(pts, 0.2).size() +
                                frontend::VoxelDownsample(pts, 1.0).size()) *
                                   sizeof(Eigen::Vector3d)) +
                      (20 * 60 + 20) * sizeof(float) + 2 * sizeof(double);
      if (!est.empty()) path += (kf.T_w_l.p - last).norm();
      last = kf.T_w_l.p;
      est.push_back(kf.T_w_l);
      t0 = Clock::now();
      closer.AddKeyFrame(kf.id, pts, path);
      closer.Detect(kf.id, est);
      const double dl = Since(t0);
      t_loop += dl;
      tenth_loop += dl;
      ++tenth_kf;
    }
    if ((k + 1) * 10 / n != k * 10 / n) {
      const auto [rss, hwm] = RssMiB();
      std::printf("%6zu %6zu %10.2f %10.2f %10zu %9.1f %9.1f %9.0f\n", (k + 1) * 10 / n,
                  odo.keyframes().size(), 1e3 * tenth_front / static_cast<double>(n / 10),
                  tenth_kf ? 1e3 * tenth_loop / static_cast<double>(tenth_kf) : 0.0,
                  odo.local_map().NumVoxels(), kf_bytes / 1048576.0, closer_bytes / 1048576.0, rss);
      tenth_kf = 0;
      tenth_front = tenth_loop = 0.0;
    }
  }
  const size_t nkf = odo.keyframes().size();
  std::printf("scans %zu (%.0f points each), key frames %zu (every %.2f scans, %.2f m)\n", n,
              static_cast<double>(scan_points) / static_cast<double>(n), nkf,
              static_cast<double>(n) / static_cast<double>(nkf), path / static_cast<double>(nkf));
  if (store) {
    const auto& st = store->stats();
    std::printf(
        "store: %zu clouds, %zu points, resident %.1f MiB (peak %.1f), %zu spilled, %.1f MiB "
        "written, %zu read back\n",
        st.frames, st.points, st.resident_bytes / 1048576.0, st.peak_resident_bytes / 1048576.0,
        st.spilled_frames, st.bytes_written / 1048576.0, st.loads);
  }
  std::printf(
      "odometry key-frame clouds: %.0f points = %.1f KiB per key frame (LidarPoint %zu B)\n",
      static_cast<double>(kf_points) / static_cast<double>(nkf),
      kf_bytes / 1024.0 / static_cast<double>(nkf), sizeof(LidarPoint));
  std::printf(
      "loop closer per key frame: %.1f KiB (points 0.2 m + source 1 m as Vector3d + "
      "descriptor)\n",
      closer_bytes / 1024.0 / static_cast<double>(nkf));
  std::printf(
      "front end %.1f s (%.2f ms/scan), loops %.1f s (%.2f ms/key frame); peak RSS %.0f MiB\n",
      t_front, 1e3 * t_front / static_cast<double>(n), t_loop,
      1e3 * t_loop / static_cast<double>(nkf), RssMiB().second);
  const auto stats = closer.stats();
  std::printf("loops: %d candidates, %d accepted\n", stats.candidates, stats.accepted);
  // The map at 0.2 m from the odometry poses: one BuildVoxelMap over every cloud, or tile by tile
  // from the store (100 m tiles, 1 m overview).
  const double hwm_before = RssMiB().second;
  const auto t0 = Clock::now();
  std::vector<SE3> poses;
  for (const auto& kf : odo.keyframes()) poses.push_back(kf.T_w_l);
  if (store) {
    MapClouds mc;
    mc.count = poses.size();
    mc.T_w_l = poses;
    for (size_t k = 0; k < mc.count; ++k) mc.bounds_l.push_back(store->Bounds(static_cast<int>(k)));
    mc.load = [&store](size_t k) { return store->Points(static_cast<int>(k)); };
    const std::string out = so.scratch_dir + "_map";
    const TiledMapSummary ts = WriteTiledMap(out, mc);
    std::printf(
        "tiled map: %zu tiles, %zu points (overview %zu), %zu cloud loads, %.1f s, "
        "peak RSS %.0f -> %.0f MiB\n",
        ts.tiles.size(), ts.tile_points, ts.overview_points, ts.cloud_loads, Since(t0), hwm_before,
        RssMiB().second);
    std::filesystem::remove_all(out);
  } else {
    MapClouds mc;
    mc.count = poses.size();
    mc.T_w_l = poses;
    mc.load = [&odo](size_t k) {  // the odometry's own records, not owned: odo outlives the map
      return SharedCloud(SharedCloud(), &odo.keyframes()[k].points);
    };
    const std::vector<LidarPoint> map = BuildVoxelMap(mc, 0.2);
    std::printf("BuildVoxelMap: %zu points, %.1f s, peak RSS %.0f -> %.0f MiB\n", map.size(),
                Since(t0), hwm_before, RssMiB().second);
  }
  return 0;
}

int Loops() {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-30.0, 30.0);
  frontend::LoopCloser closer;
  std::vector<SE3> poses;
  std::printf("%8s %14s %14s\n", "keyframes", "Detect_us", "Detect_cpu_us");
  size_t next = 1000;
  const size_t max_k = 45000;
  for (size_t k = 0; k < max_k; ++k) {
    std::vector<Eigen::Vector3d> pts(200);
    for (auto& p : pts) p = Eigen::Vector3d(u(rng), u(rng), 0.1 * u(rng));
    // A compact city: key frames every 2 m on a 300 m square lap, the query lifted out of reach of
    // the distance search, so only the candidate search is timed.
    const double s = 2.0 * static_cast<double>(k);
    const double lap = std::fmod(s, 1200.0);
    Eigen::Vector3d p = lap < 300   ? Eigen::Vector3d(lap, 0, 0)
                        : lap < 600 ? Eigen::Vector3d(300, lap - 300, 0)
                        : lap < 900 ? Eigen::Vector3d(900 - lap, 300, 0)
                                    : Eigen::Vector3d(0, 1200 - lap, 0);
    poses.push_back(SE3(Eigen::Quaterniond::Identity(), p));
    closer.AddKeyFrame(static_cast<int>(k), pts, s);
    if (k + 1 == next || k + 1 == max_k) {
      std::vector<SE3> q = poses;
      q.back().p.z() = 50.0;
      const int reps = 50;
      const auto t0 = Clock::now();
      const double c0 = ThreadCpu();
      for (int i = 0; i < reps; ++i) closer.Detect(static_cast<int>(k), q);
      const double cpu = ThreadCpu() - c0;
      std::printf("%8zu %14.1f %14.1f\n", k + 1, 1e6 * Since(t0) / reps, 1e6 * cpu / reps);
      next *= 2;
    }
  }
  std::printf("verifications started: %d (0 expected: only the search is timed)\n",
              closer.stats().candidates);
  return 0;
}

int Log(const std::string& dir) {
  const auto t0 = Clock::now();
  const SensorLog log = ReadKittiRaw(dir);
  const double t = Since(t0);
  size_t path_bytes = 0;
  for (const ScanInfo& s : log.scans) path_bytes += s.path.capacity();
  const double imu = static_cast<double>(log.imu.size() * sizeof(ImuSample));
  const double gt = static_cast<double>(log.ground_truth.size() * sizeof(StampedPose));
  const double wheel = static_cast<double>(log.wheel.size() * sizeof(WheelSpeed));
  const double gnss = static_cast<double>(log.gnss.size() * sizeof(GnssFix));
  const double scans = static_cast<double>(log.scans.size() * sizeof(ScanInfo) + path_bytes);
  std::printf("%s: read in %.1f s\n", dir.c_str(), t);
  std::printf(
      "  imu %zu (%.1f MiB), ground truth %zu (%.1f MiB), wheel %zu (%.1f MiB), gnss %zu "
      "(%.1f MiB), scans %zu by reference (%.1f MiB)\n",
      log.imu.size(), imu / 1048576, log.ground_truth.size(), gt / 1048576, log.wheel.size(),
      wheel / 1048576, log.gnss.size(), gnss / 1048576, log.scans.size(), scans / 1048576);
  std::printf("  total %.1f MiB; RSS now %.0f MiB, peak %.0f MiB\n",
              (imu + gt + wheel + gnss + scans) / 1048576, RssMiB().first, RssMiB().second);
  return 0;
}

int Store() {
  namespace fs = std::filesystem;
  const fs::path dir =
      fs::temp_directory_path() / ("fusemap_store_bench_" + std::to_string(::getpid()));
  std::mt19937 rng(3);
  std::uniform_real_distribution<float> u(-50.f, 50.f);
  std::vector<LidarPoint> cloud(6000);
  for (auto& p : cloud) {
    p.x = u(rng);
    p.y = u(rng);
    p.z = u(rng);
  }
  for (const bool spill : {false, true}) {
    frontend::KeyFrameStoreOptions o;
    if (spill) {
      o.scratch_dir = dir.string();
      o.memory_budget_bytes = size_t{16} << 20;
    }
    frontend::KeyFrameCloudStore store(o);
    const int n = 2000;
    auto t0 = Clock::now();
    for (int k = 0; k < n; ++k) store.Put(k, cloud);
    const double put = Since(t0);
    t0 = Clock::now();
    size_t sum = 0;
    for (int k = 0; k < n; k += 7) sum += store.Get(k).size();
    const double get = Since(t0);
    std::printf(
        "%s: put %.1f us/cloud (6000 points), get %.1f us/cloud, resident %.0f MiB, "
        "written %.0f MiB, loads %zu (%zu)\n",
        spill ? "spilling, 16 MiB budget" : "in memory", 1e6 * put / n, 1e6 * get / (n / 7 + 1),
        store.stats().resident_bytes / 1048576.0, store.stats().bytes_written / 1048576.0,
        store.stats().loads, sum);
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  const std::string mode = argc > 1 ? argv[1] : "";
  try {
    if (mode == "drive" && argc > 2) {
      return Drive(std::atof(argv[2]), argc > 3 ? std::atoi(argv[3]) : 32,
                   argc > 4 ? std::atof(argv[4]) : 1.0,
                   argc > 5 && std::string(argv[5]) == "store");
    }
    if (mode == "loops") return Loops();
    if (mode == "log" && argc > 2) return Log(argv[2]);
    if (mode == "store") return Store();
  } catch (const std::exception& e) {
    std::fprintf(stderr, "scale_audit: %s\n", e.what());
    return 2;
  }
  std::fprintf(stderr,
               "usage: scale_audit drive LENGTH_M [BEAMS AZIMUTH_DEG [store]] | loops | log "
               "DRIVE_DIR | store\n");
  return 1;
}
