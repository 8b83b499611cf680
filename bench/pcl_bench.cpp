// fusemap's point-to-plane registration (VoxelPlaneMap target, annealed kernel) beside PCL's
// NDT (resolution 1.0 m) and GICP on the same real scan pairs, time and error against a reference:
//   KITTI 2011_09_26_drive_0048 consecutive pairs (OXTS poses as the reference), the HDL pair
//   (relative.txt), the Ouster riverside key frames (consecutive pairs; optimized_poses.txt's
//   relative motion as the reference, odom_poses.txt's as the initial guess; KITTI and HDL start
//   from the identity).
// Each method's time covers its target structure (plane map, NDT grid, GICP covariances), the
// source downsampling and the alignment; with --repeats R each is the least of R runs (the
// results are deterministic). Rotation errors are also split into roll / pitch and yaw, with
// how alike fusemap's and NDT's are; the KITTI pairs are scored a second time against the INS's
// integrated gyros, a rotation reference apart from its attitudes. Built only with
// -DFUSEMAP_PCL_BENCH=ON and PCL found.
//
//   pcl_bench [data_dir] [--ouster-every N] [--no-gicp] [--repeats R] [--previous]
//             [--gates G1,G2,..] [--kernel-start M] [--stop RAD M] [--fine V G]
//             [--fine-ratio R] [--coarse-points N] [--threads N] [--fusemap-only] [--detail]
#include <pcl/filters/voxel_grid.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>
#include <pcl/registration/gicp.h>
#include <pcl/registration/ndt.h>
#include <tbb/global_control.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <fstream>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "fusemap/core/so3.h"
#include "fusemap/frontend/registration.h"
#include "fusemap/frontend/voxel.h"
#include "fusemap/frontend/voxel_plane_map.h"
#include "fusemap/io/kitti_odometry.h"
#include "fusemap/io/kitti_raw.h"
#include "fusemap/io/pcd.h"

using namespace fusemap;
using Points = std::vector<Eigen::Vector3d>;
using Cloud = pcl::PointCloud<pcl::PointXYZ>;

namespace {

constexpr double kSourceVoxel = 0.5;  // [m], every method's source

struct Pair {
  Points target, source;
  SE3 init, reference;  // T_target_source
  /// KITTI only: the relative rotation from the OXTS's own gyros (lidar frame), a second
  /// rotation reference independent of its attitude solution.
  std::optional<Eigen::Quaterniond> gyro_rotation;
};

struct Outcome {
  double wall_s = 0.0, cpu_s = 0.0, err_m = 0.0, err_deg = 0.0;
  Eigen::Vector3d err_rot = Eigen::Vector3d::Zero();  ///< Log(reference^-1 T) [deg], x y z
  double err_gyro_deg = 0.0;  ///< |Log(gyro_rotation^-1 R)| [deg] when the pair has one
};

double CpuSeconds() {
  timespec ts{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

Points Xyz(const LidarScan& s, double min_range) {
  Points out;
  out.reserve(s.points.size());
  for (const LidarPoint& p : s.points) {
    const Eigen::Vector3d v(p.x, p.y, p.z);
    if (v.allFinite() && v.norm() > min_range) out.push_back(v);
  }
  return out;
}

Cloud::Ptr ToCloud(const Points& pts) {
  Cloud::Ptr c(new Cloud);
  c->reserve(pts.size());
  for (const Eigen::Vector3d& p : pts)
    c->push_back(pcl::PointXYZ(static_cast<float>(p.x()), static_cast<float>(p.y()),
                               static_cast<float>(p.z())));
  return c;
}

Cloud::Ptr Downsample(const Cloud::Ptr& in, double leaf) {
  Cloud::Ptr out(new Cloud);
  pcl::VoxelGrid<pcl::PointXYZ> grid;
  grid.setLeafSize(static_cast<float>(leaf), static_cast<float>(leaf), static_cast<float>(leaf));
  grid.setInputCloud(in);
  grid.filter(*out);
  return out;
}

// fusemap's schedule: one solve at the front end's initial gate (2 m) whose Geman-McClure
// kernel starts at 0.1 m (twice the finest, 0.05 m) and halves once settled; it stops when a
// step is below 1e-4 rad and 1 mm, a twentieth of the errors measured here. `--previous`: the
// schedule before (four solves, gates 2, 1, 0.5, 0.2 m, each annealing from gate / 3, stopping
// at 1e-5 rad and 0.1 mm). `--fine V G`: then one more solve on a V-metre plane map at gate G,
// the kernel at its finest from the start, stopping at 1e-4 rad and 1 mm, when the target has at
// least `--fine-ratio R` (1.5) times as many fine voxels as 1 m voxels with enough points to be
// fitted (KITTI and HDL 2.2 to 2.3, the sparse Ouster key frames 0.6 to 1.15: there a fine map
// holds no more planes than the 1 m one, and its few would pull the solve off). V must
// divide 1 m; both maps come from one pass over the target (the 1 m voxels' moments summed from
// the fine ones, VoxelPlaneMap::Coarsen). After a step of 1 cm or
// 1 mrad or more the next one is taken on about 2000 of the source points
// (RegistrationOptions::coarse_points; `--coarse-points N`, 0: all points in every step).
struct Schedule {
  std::vector<double> gates{2.0};
  double kernel_start = 0.1;
  double stop_rotation = 1e-4, stop_translation = 1e-3;
  double fine_voxel = 0.0, fine_gate = 0.5, fine_ratio = 1.5;
  int fine_factor = 0;  // 1 m / fine_voxel
  int coarse_points = 2000;
};
Schedule g_schedule;
bool g_detail = false;  // per pair: fusemap's pose (all digits), map, downsampling, solves

double WallNow() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

// Voxels holding enough points to be fitted.
size_t FullVoxels(const frontend::VoxelContribution& c, int min_points) {
  size_t k = 0;
  for (const auto& cell : c.cells) k += cell.second.n >= min_points ? 1 : 0;
  return k;
}

SE3 FusemapRegister(const Pair& p) {
  const double t0 = WallNow();
  frontend::VoxelPlaneMapOptions mo;
  mo.voxel_size = 1.0;
  frontend::VoxelPlaneMap map(mo);
  std::optional<frontend::VoxelPlaneMap> fine;
  std::string skipped;
  if (g_schedule.fine_voxel > 0.0) {
    frontend::VoxelPlaneMapOptions fo = mo;
    fo.voxel_size = g_schedule.fine_voxel;
    fine.emplace(fo);
    const frontend::VoxelContribution c = fine->Accumulate(p.target);
    const frontend::VoxelContribution coarse =
        frontend::VoxelPlaneMap::Coarsen(c, fo.voxel_size, g_schedule.fine_factor);
    map.Add(coarse);
    map.Update();
    const double ratio =
        static_cast<double>(FullVoxels(c, fo.min_points)) /
        static_cast<double>(std::max<size_t>(1, FullVoxels(coarse, mo.min_points)));
    if (ratio >= g_schedule.fine_ratio) {
      fine->Add(c);
      fine->Update();
    } else {
      fine.reset();
      char buf[64];
      std::snprintf(buf, sizeof(buf), " | fine skipped, voxel ratio %.2f", ratio);
      skipped = buf;
    }
  } else {
    map.Insert(p.target);
  }
  const double t1 = WallNow();
  const Points source = frontend::VoxelDownsample(p.source, kSourceVoxel);
  const double t2 = WallNow();
  frontend::RegistrationOptions ro;
  ro.kernel_scale_start = g_schedule.kernel_start;
  ro.convergence_rotation = g_schedule.stop_rotation;
  ro.convergence_translation = g_schedule.stop_translation;
  ro.coarse_points = g_schedule.coarse_points;
  SE3 T = p.init;
  std::string solves;
  for (const double gate : g_schedule.gates) {
    ro.max_correspondence_distance = gate;
    const double ts = WallNow();
    const frontend::RegistrationResult r = frontend::RegisterPointToPlane(source, map, T, ro);
    T = r.T_target_source;
    char buf[64];
    std::snprintf(buf, sizeof(buf), " %.1f m: %d it %.1f ms", gate, r.iterations,
                  1e3 * (WallNow() - ts));
    solves += buf;
  }
  solves += skipped;
  if (fine) {
    ro.max_correspondence_distance = g_schedule.fine_gate;
    ro.kernel_scale_start = ro.kernel_scale_min;
    ro.convergence_rotation = 1e-4;
    ro.convergence_translation = 1e-3;
    const frontend::RegistrationResult r = frontend::RegisterPointToPlane(source, *fine, T, ro);
    T = r.T_target_source;
    char buf[96];
    std::snprintf(buf, sizeof(buf), " | fine %zu planes, %.1f m: %d it", fine->NumPlanes(),
                  g_schedule.fine_gate, r.iterations);
    solves += buf;
  }
  if (g_detail) {
    std::fprintf(stderr, "  pose %.17g %.17g %.17g %.17g %.17g %.17g %.17g\n", T.p.x(), T.p.y(),
                 T.p.z(), T.q.x(), T.q.y(), T.q.z(), T.q.w());
    std::fprintf(stderr,
                 "  map%s %zu points, %zu planes, %.1f ms | source %zu -> %zu, %.1f ms |%s\n",
                 fine ? "s (both)" : "", p.target.size(), map.NumPlanes(), 1e3 * (t1 - t0),
                 p.source.size(), source.size(), 1e3 * (t2 - t1), solves.c_str());
  }
  return T;
}

SE3 NdtRegister(const Pair& p) {
  pcl::NormalDistributionsTransform<pcl::PointXYZ, pcl::PointXYZ> ndt;
  // PCL's tutorial settings (step 0.1 m, epsilon 0.01, 35 iterations) stop NDT after a few
  // short steps on these pairs (0.74 m median error on KITTI); these let it converge.
  ndt.setResolution(1.0f);
  ndt.setStepSize(0.5);
  ndt.setTransformationEpsilon(1e-4);
  ndt.setMaximumIterations(100);
  ndt.setInputTarget(ToCloud(p.target));
  ndt.setInputSource(Downsample(ToCloud(p.source), kSourceVoxel));
  Cloud aligned;
  ndt.align(aligned, p.init.Matrix().cast<float>());
  return SE3::FromMatrix(ndt.getFinalTransformation().cast<double>());
}

SE3 GicpRegister(const Pair& p) {
  pcl::GeneralizedIterativeClosestPoint<pcl::PointXYZ, pcl::PointXYZ> gicp;
  gicp.setMaxCorrespondenceDistance(1.0);
  gicp.setMaximumIterations(50);
  gicp.setTransformationEpsilon(1e-6);
  gicp.setInputTarget(Downsample(ToCloud(p.target), kSourceVoxel));
  gicp.setInputSource(Downsample(ToCloud(p.source), kSourceVoxel));
  Cloud aligned;
  gicp.align(aligned, p.init.Matrix().cast<float>());
  return SE3::FromMatrix(gicp.getFinalTransformation().cast<double>());
}

int g_repeats = 1;
bool g_fusemap_only = false;

// The method run g_repeats times on the pair (deterministic: the same result each time); the
// times are the least of the runs, the least disturbed by other processes on a shared machine.
Outcome Measure(const Pair& p, const std::function<SE3(const Pair&)>& method) {
  Outcome o;
  SE3 T;
  for (int k = 0; k < g_repeats; ++k) {
    const double c0 = CpuSeconds();
    const auto t0 = std::chrono::steady_clock::now();
    T = method(p);
    const double wall =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    const double cpu = CpuSeconds() - c0;
    o.wall_s = k == 0 ? wall : std::min(o.wall_s, wall);
    o.cpu_s = k == 0 ? cpu : std::min(o.cpu_s, cpu);
  }
  const SE3 E = p.reference.Inverse() * T;
  o.err_m = E.p.norm();
  o.err_rot = so3::LogQ(E.q) * 180.0 / M_PI;
  o.err_deg = o.err_rot.norm();
  if (p.gyro_rotation)
    o.err_gyro_deg = so3::LogQ(p.gyro_rotation->inverse() * T.q).norm() * 180.0 / M_PI;
  return o;
}

double Median(std::vector<double> v) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

std::vector<Pair> KittiPairs(const std::string& data) {
  const SensorLog log = ReadKittiRaw(data + "/kitti/2011_09_26/2011_09_26_drive_0048_sync");
  const SE3 T_b_l = log.extrinsics.T_b_l;
  std::vector<Pair> pairs;
  if (log.ground_truth.size() != log.scans.size()) return pairs;
  std::vector<Points> scans;
  for (size_t i = 0; i < log.scans.size(); ++i) scans.push_back(Xyz(log.LoadScan(i), 3.0));
  const bool gyro = log.imu.size() == log.scans.size();  // one packet per scan (sync drives)
  for (size_t i = 0; i + 1 < scans.size(); ++i) {
    const StampedPose& a = log.ground_truth[i];
    const StampedPose& b = log.ground_truth[i + 1];
    const SE3 T_w_li = SE3(a.q, a.p) * T_b_l, T_w_lj = SE3(b.q, b.p) * T_b_l;
    pairs.push_back({scans[i], scans[i + 1], SE3::Identity(), T_w_li.Inverse() * T_w_lj, {}});
    if (!gyro) continue;
    // The body rates integrated from packet i to i + 1 (trapezoid), carried into the lidar frame.
    const double dt = 1e-9 * static_cast<double>(log.imu[i + 1].t_ns - log.imu[i].t_ns);
    const Eigen::Quaterniond q_b = so3::ExpQ(0.5 * (log.imu[i].gyro + log.imu[i + 1].gyro) * dt);
    pairs.back().gyro_rotation = (T_b_l.q.inverse() * q_b * T_b_l.q).normalized();
  }
  return pairs;
}

std::vector<Pair> HdlPairs(const std::string& data) {
  const std::string dir = data + "/lidar/scan_pair_hdl/";
  Eigen::Matrix4d ref;
  std::ifstream f(dir + "relative.txt");
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) f >> ref(r, c);
  if (!f) return {};
  return {{Xyz(ReadPcd(dir + "251370668.pcd"), 1.0),
           Xyz(ReadPcd(dir + "251371071.pcd"), 1.0),
           SE3::Identity(),
           SE3::FromMatrix(ref),
           {}}};
}

std::vector<Pair> OusterPairs(const std::string& data, int every) {
  const std::string dir = data + "/real/ouster_riverside02_kf281/";
  const std::vector<SE3> odom = ReadKittiPoses(dir + "odom_poses.txt");
  const std::vector<SE3> opt = ReadKittiPoses(dir + "optimized_poses.txt");
  std::vector<Pair> pairs;
  char name[32];
  Points previous;
  for (size_t i = 0; i + 1 < opt.size() && i + 1 < odom.size(); i += static_cast<size_t>(every)) {
    std::snprintf(name, sizeof(name), "Scans/%06zu.pcd", i);
    const Points target = Xyz(ReadPcd(dir + name), 1.0);
    std::snprintf(name, sizeof(name), "Scans/%06zu.pcd", i + 1);
    pairs.push_back({target,
                     Xyz(ReadPcd(dir + name), 1.0),
                     odom[i].Inverse() * odom[i + 1],
                     opt[i].Inverse() * opt[i + 1],
                     {}});
  }
  return pairs;
}

void PrintPair(size_t k, const Pair& p, const Outcome& fm, const Outcome& ndt) {
  const SE3 E0 = p.reference.Inverse() * p.init;
  std::fprintf(stderr,
               "  pair %zu: motion %.2f m, start off by %.3f m %.3f deg | fusemap %.3f m %.3f deg "
               "%.1f ms cpu %.1f ms wall | NDT %.3f m %.3f deg %.1f ms cpu\n",
               k, p.reference.p.norm(), E0.p.norm(), so3::LogQ(E0.q).norm() * 180.0 / M_PI,
               fm.err_m, fm.err_deg, 1e3 * fm.cpu_s, 1e3 * fm.wall_s, ndt.err_m, ndt.err_deg,
               1e3 * ndt.cpu_s);
}

// The rotation error about the lidar's x and y axes (roll, pitch) apart from z (yaw), medians,
// and how alike fusemap's and NDT's roll / pitch errors are (Pearson correlation over both
// axes of every pair): a part both methods share is not either method's, it is the
// reference's (or the scans').
void PrintRotationSplit(const char* set, const std::vector<Pair>& pairs,
                        const std::vector<Outcome>& fm, const std::vector<Outcome>& ndt) {
  std::vector<double> gyro;  // the attitude reference against the gyro one, per pair [deg]
  for (const Pair& p : pairs) {
    if (p.gyro_rotation)
      gyro.push_back(so3::LogQ(p.gyro_rotation->inverse() * p.reference.q).norm() * 180.0 / M_PI);
  }
  std::vector<double> fm_tilt, fm_yaw, ndt_tilt, ndt_yaw;
  double sa = 0, sb = 0, saa = 0, sbb = 0, sab = 0, n = 0;
  for (size_t k = 0; k < fm.size(); ++k) {
    fm_tilt.push_back(fm[k].err_rot.head<2>().norm());
    fm_yaw.push_back(std::abs(fm[k].err_rot.z()));
    ndt_tilt.push_back(ndt[k].err_rot.head<2>().norm());
    ndt_yaw.push_back(std::abs(ndt[k].err_rot.z()));
    for (int a = 0; a < 2; ++a) {
      const double x = fm[k].err_rot[a], y = ndt[k].err_rot[a];
      sa += x, sb += y, saa += x * x, sbb += y * y, sab += x * y, n += 1;
    }
  }
  const double cov = sab / n - sa * sb / (n * n);
  const double r = cov / std::sqrt((saa / n - sa * sa / (n * n)) * (sbb / n - sb * sb / (n * n)));
  std::printf(
      "%-8s rotation error medians, roll/pitch | yaw: fusemap %.3f | %.3f deg, NDT %.3f | %.3f "
      "deg",
      set, Median(fm_tilt), Median(fm_yaw), Median(ndt_tilt), Median(ndt_yaw));
  if (fm.size() >= 3) std::printf("; fusemap-NDT correlation of the roll/pitch errors %.2f", r);
  std::printf("\n");
  if (gyro.empty()) return;
  std::vector<double> fm_g, ndt_g;
  int fm_worse = 0;
  for (size_t k = 0; k < fm.size(); ++k) {
    fm_g.push_back(fm[k].err_gyro_deg);
    ndt_g.push_back(ndt[k].err_gyro_deg);
    if (fm[k].err_gyro_deg > ndt[k].err_gyro_deg + 1e-2) ++fm_worse;
  }
  std::printf(
      "%-8s rotation against the INS's integrated gyros: fusemap median %.3f max %.3f deg, NDT "
      "median %.3f max %.3f deg; the INS's attitudes against them: median %.3f max %.3f deg; "
      "fusemap worse than NDT (> 0.01 deg) on %d of %zu pairs\n",
      set, Median(fm_g), *std::max_element(fm_g.begin(), fm_g.end()), Median(ndt_g),
      *std::max_element(ndt_g.begin(), ndt_g.end()), Median(gyro),
      *std::max_element(gyro.begin(), gyro.end()), fm_worse, fm.size());
}

void Report(const char* set, const std::vector<Pair>& pairs, bool gicp) {
  if (pairs.empty()) {
    std::printf("%-8s skipped: data not found\n", set);
    return;
  }
  std::vector<Outcome> fm, ndt, gi;
  int fusemap_worse = 0;
  for (const Pair& p : pairs) {
    fm.push_back(Measure(p, FusemapRegister));
    if (!g_fusemap_only) ndt.push_back(Measure(p, NdtRegister));
    if (gicp) gi.push_back(Measure(p, GicpRegister));
    if (g_detail) PrintPair(fm.size() - 1, p, fm.back(), ndt.empty() ? Outcome{} : ndt.back());
    if (g_fusemap_only) continue;
    // Worse: by more than 1 mm in translation or 0.01 deg in rotation.
    if (fm.back().err_m > ndt.back().err_m + 1e-3 || fm.back().err_deg > ndt.back().err_deg + 1e-2)
      ++fusemap_worse;
  }
  auto line = [&](const char* method, const std::vector<Outcome>& o) {
    if (o.empty()) return;
    std::vector<double> w, c, em, ed;
    for (const Outcome& x : o) {
      w.push_back(x.wall_s);
      c.push_back(x.cpu_s);
      em.push_back(x.err_m);
      ed.push_back(x.err_deg);
    }
    std::printf(
        "%-8s %-8s %4zu pairs | wall %8.1f ms  cpu %8.1f ms | error median %6.3f m %6.3f "
        "deg, max %7.3f m %7.3f deg\n",
        set, method, o.size(), 1e3 * Median(w), 1e3 * Median(c), Median(em), Median(ed),
        *std::max_element(em.begin(), em.end()), *std::max_element(ed.begin(), ed.end()));
  };
  line("fusemap", fm);
  line("PCL NDT", ndt);
  line("PCL GICP", gi);
  if (g_fusemap_only) return;
  PrintRotationSplit(set, pairs, fm, ndt);
  std::vector<double> ratio, cpu_ratio;
  for (size_t k = 0; k < fm.size(); ++k) {
    ratio.push_back(ndt[k].wall_s / fm[k].wall_s);
    cpu_ratio.push_back(ndt[k].cpu_s / fm[k].cpu_s);
  }
  std::printf(
      "%-8s NDT / fusemap per pair: wall median %.1fx, smallest %.1fx; cpu median %.1fx, "
      "smallest %.1fx; fusemap's error worse than NDT's (> 1 mm or 0.01 deg) on %d of %zu "
      "pairs\n",
      set, Median(ratio), *std::min_element(ratio.begin(), ratio.end()), Median(cpu_ratio),
      *std::min_element(cpu_ratio.begin(), cpu_ratio.end()), fusemap_worse, pairs.size());
  std::fflush(stdout);
}

}  // namespace

int main(int argc, char** argv) {
  std::string data = FUSEMAP_DATA_DIR;
  int ouster_every = 1;
  bool gicp = true;
  int threads = 0;
  for (int a = 1; a < argc; ++a) {
    if (!std::strcmp(argv[a], "--ouster-every") && a + 1 < argc) {
      ouster_every = std::max(1, std::atoi(argv[++a]));
    } else if (!std::strcmp(argv[a], "--gates") && a + 1 < argc) {
      g_schedule.gates.clear();
      for (char* t = std::strtok(argv[++a], ","); t; t = std::strtok(nullptr, ","))
        g_schedule.gates.push_back(std::atof(t));
    } else if (!std::strcmp(argv[a], "--kernel-start") && a + 1 < argc) {
      g_schedule.kernel_start = std::atof(argv[++a]);
    } else if (!std::strcmp(argv[a], "--fine") && a + 2 < argc) {
      g_schedule.fine_voxel = std::atof(argv[++a]);
      g_schedule.fine_gate = std::atof(argv[++a]);
    } else if (!std::strcmp(argv[a], "--fine-ratio") && a + 1 < argc) {
      g_schedule.fine_ratio = std::atof(argv[++a]);
    } else if (!std::strcmp(argv[a], "--threads") && a + 1 < argc) {
      threads = std::max(1, std::atoi(argv[++a]));
    } else if (!std::strcmp(argv[a], "--stop") && a + 2 < argc) {
      g_schedule.stop_rotation = std::atof(argv[++a]);
      g_schedule.stop_translation = std::atof(argv[++a]);
    } else if (!std::strcmp(argv[a], "--coarse-points") && a + 1 < argc) {
      g_schedule.coarse_points = std::max(0, std::atoi(argv[++a]));
    } else if (!std::strcmp(argv[a], "--previous")) {
      g_schedule = Schedule{{2.0, 1.0, 0.5, 0.2}, 0.0, 1e-5, 1e-4, 0.0, 0.5, 0};
    } else if (!std::strcmp(argv[a], "--repeats") && a + 1 < argc) {
      g_repeats = std::max(1, std::atoi(argv[++a]));
    } else if (!std::strcmp(argv[a], "--fusemap-only")) {
      g_fusemap_only = true;
    } else if (!std::strcmp(argv[a], "--detail")) {
      g_detail = true;
    } else if (!std::strcmp(argv[a], "--no-gicp")) {
      gicp = false;
    } else {
      data = argv[a];
    }
  }
  if (g_schedule.fine_voxel > 0.0) {
    g_schedule.fine_factor = static_cast<int>(std::lround(1.0 / g_schedule.fine_voxel));
    if (g_schedule.fine_factor < 1 ||
        std::abs(g_schedule.fine_factor * g_schedule.fine_voxel - 1.0) > 1e-9) {
      std::printf("pcl_bench: --fine %g: the fine voxel must divide 1 m (0.5, 0.25, ...)\n",
                  g_schedule.fine_voxel);
      return 2;
    }
  }
  // --threads 1: fusemap's sums on one core, so its CPU time holds no second thread's waiting.
  std::optional<tbb::global_control> limit;
  if (threads > 0) limit.emplace(tbb::global_control::max_allowed_parallelism, threads);
  try {
    Report("KITTI", KittiPairs(data), gicp);
    Report("HDL", HdlPairs(data), gicp);
    Report("Ouster", OusterPairs(data, ouster_every), gicp);
  } catch (const std::exception& e) {
    std::printf("pcl_bench: %s\n", e.what());
    return 1;
  }
  return 0;
}
