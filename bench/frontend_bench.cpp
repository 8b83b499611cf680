// Front-end speed on the 22 real KITTI scans of 2011_09_26_drive_0048 (~120k points each): the
// whole per-scan front end (validate, deskew, voxelize, register, update the local map at key
// frames), as scans per second, median of repeats. The accuracy of the same runs against the
// OXTS ground truth is printed beside it, so speed and accuracy are read together.
//
// With --sim LENGTH_M, also a simulated look-alike city drive (64-beam lidar with per-point
// firing times, every block built the same): lidar-only odometry with deskew on and off side by
// side on the same sweeps (drift against the true trajectory), and the loop closer on the
// deskewed key frames, every accepted loop checked against the truth (false loops counted).
//
//   frontend_bench [data_dir] [repeats] [--sim LENGTH_M]
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <string>
#include <thread>
#include <vector>

#include "fusemap/core/so3.h"
#include "fusemap/frontend/loop_closure.h"
#include "fusemap/frontend/odometry.h"
#include "fusemap/io/kitti_raw.h"
#include "fusemap/sim/simulate.h"

using namespace fusemap;

namespace {

void RunSimulated(double length_m) {
  sim::SimConfig config;
  config.city.length_m = length_m;
  config.city.look_alike = true;
  const sim::SimResult r = sim::SimulateDrive(config);
  std::printf("\nsimulated look-alike city: %zu sweeps, route %.0f m, %d streets driven again\n",
              r.sweeps.size(), r.route_length_m, r.repeated_streets);
  frontend::OdometryOptions on, off;
  off.deskew = false;
  frontend::LidarOdometry odo_on(on), odo_off(off);
  frontend::LoopCloser closer;
  SE3 g0;
  std::vector<SE3> kf_truth;
  double dist = 0.0, path_at_kf = 0.0, max_on = 0.0, max_off = 0.0, err_on = 0.0, err_off = 0.0;
  double sq_on = 0.0, sq_off = 0.0;
  Eigen::Vector3d last_p = Eigen::Vector3d::Zero();
  int loops_true = 0, loops_false = 0;
  double worst_loop_t = 0.0, worst_loop_r = 0.0;
  for (size_t k = 0; k < r.sweeps.size(); ++k) {
    const sim::SimulatedScan sw = r.Sweep(k);
    const frontend::OdometryStep a = odo_on.Process(sw.scan);
    const frontend::OdometryStep b = odo_off.Process(sw.scan);
    const SE3 g_w = r.trajectory->Pose(r.TrajTime(sw.scan.t_ns)) * r.T_b_l;
    if (k == 0) {
      g0 = g_w;
      last_p = g_w.p;
    }
    dist += (g_w.p - last_p).norm();
    last_p = g_w.p;
    const SE3 g = g0.Inverse() * g_w;
    err_on = (g.p - a.T_w_l.p).norm();
    err_off = (g.p - b.T_w_l.p).norm();
    max_on = std::max(max_on, err_on);
    max_off = std::max(max_off, err_off);
    sq_on += err_on * err_on;
    sq_off += err_off * err_off;
    if (a.keyframe) {
      const frontend::KeyFrame& kf = odo_on.keyframes().back();
      std::vector<Eigen::Vector3d> pts;
      pts.reserve(kf.points.size());
      for (const auto& p : kf.points) pts.emplace_back(p.x, p.y, p.z);
      path_at_kf = dist;
      kf_truth.push_back(g);
      closer.AddKeyFrame(kf.id, pts, path_at_kf);
      std::vector<SE3> est;
      for (const auto& f : odo_on.keyframes()) est.push_back(f.T_w_l);
      for (const frontend::LoopClosure& lc : closer.Detect(kf.id, est)) {
        const SE3 truth =
            kf_truth[static_cast<size_t>(lc.from)].Inverse() * kf_truth[static_cast<size_t>(lc.to)];
        const SE3 e = truth.Inverse() * lc.T_from_to;
        const double et = e.p.norm(), er = so3::LogQ(e.q).norm() * 180.0 / M_PI;
        if (et > 0.5 || er > 2.0) {
          ++loops_false;
        } else {
          ++loops_true;
          worst_loop_t = std::max(worst_loop_t, et);
          worst_loop_r = std::max(worst_loop_r, er);
        }
      }
    }
  }
  const double n = static_cast<double>(r.sweeps.size());
  std::printf(
      "lidar only, deskew on : final error %.3f m = %.3f %% of %.0f m, max %.3f m, RMS %.3f m, "
      "skipped %d\n",
      err_on, 100.0 * err_on / dist, dist, max_on, std::sqrt(sq_on / n), odo_on.warnings().total());
  std::printf(
      "lidar only, deskew off: final error %.3f m = %.3f %% of %.0f m, max %.3f m, RMS %.3f m, "
      "skipped %d\n",
      err_off, 100.0 * err_off / dist, dist, max_off, std::sqrt(sq_off / n),
      odo_off.warnings().total());
  const frontend::LoopStats& ls = closer.stats();
  std::printf(
      "loops: %d key frames, %d candidates verified, %d accepted: %d true (worst %.3f m, %.3f "
      "deg), "
      "%d FALSE; rejected: registration %d, fitness %d, overlap %d, drift %d\n",
      static_cast<int>(closer.size()), ls.candidates, ls.accepted, loops_true, worst_loop_t,
      worst_loop_r, loops_false, ls.rejected_registration, ls.rejected_fitness, ls.rejected_overlap,
      ls.rejected_drift);
}

}  // namespace

int main(int argc, char** argv) {
  double sim_length = 0.0;
  std::vector<std::string> pos;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--sim" && i + 1 < argc) {
      sim_length = std::atof(argv[++i]);
    } else {
      pos.push_back(a);
    }
  }
  const std::string data = pos.size() > 0 ? pos[0] : FUSEMAP_DATA_DIR;
  const int repeats = pos.size() > 1 ? std::max(1, std::atoi(pos[1].c_str())) : 5;
  const std::string drive = data + "/kitti/2011_09_26/2011_09_26_drive_0048_sync";
  SensorLog log;
  try {
    log = ReadKittiRaw(drive);
  } catch (const std::exception& e) {
    std::printf("frontend_bench: real drive skipped (%s)\n", e.what());
    if (sim_length > 0.0) RunSimulated(sim_length);
    return 0;
  }
  std::vector<LidarScan> scans;
  size_t points = 0;
  for (size_t i = 0; i < log.scans.size(); ++i) {
    scans.push_back(log.LoadScan(i));
    points += scans.back().points.size();
  }
  std::printf("drive 0048: %zu scans, %.0f points per scan, %d repeats, %u hardware threads\n",
              scans.size(), static_cast<double>(points) / static_cast<double>(scans.size()),
              repeats, std::thread::hardware_concurrency());
  const SE3 T_b_l = log.extrinsics.T_b_l;
  const SE3 g0 = SE3(log.ground_truth.front().q, log.ground_truth.front().p) * T_b_l;
  const SE3 gN = SE3(log.ground_truth.back().q, log.ground_truth.back().p) * T_b_l;
  double dist = 0.0;
  for (size_t i = 1; i < log.ground_truth.size(); ++i) {
    dist += (log.ground_truth[i].p - log.ground_truth[i - 1].p).norm();
  }
  struct Variant {
    const char* name;
    frontend::OdometryOptions opt;
  };
  std::vector<Variant> variants(3);
  variants[0].name = "fusemap, deskew on";
  variants[1].name = "fusemap, deskew off";
  variants[1].opt.deskew = false;
  variants[2].name = "fusemap, re-deskew";  // deskewed again with each scan's own step
  variants[2].opt.deskew_iterations = 1;
  for (const Variant& v : variants) {
    std::vector<double> rates, slowest, cpu_ms;
    double final_err = 0.0;
    for (int r = 0; r < repeats; ++r) {
      frontend::LidarOdometry odo(v.opt);
      SE3 last;
      double worst = 0.0;
      const auto t0 = std::chrono::steady_clock::now();
      const std::clock_t c0 = std::clock();
      for (const LidarScan& s : scans) {
        const auto a = std::chrono::steady_clock::now();
        last = odo.Process(s).T_w_l;
        worst = std::max(
            worst, std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - a)
                       .count());
      }
      const double sec =
          std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      rates.push_back(static_cast<double>(scans.size()) / sec);
      // CPU time of the process over both cores: with other jobs on the machine the wall rate
      // says little, the CPU time per scan bounds it (1000 / cpu_ms scans/s even on one core).
      cpu_ms.push_back(1000.0 * static_cast<double>(std::clock() - c0) / CLOCKS_PER_SEC /
                       static_cast<double>(scans.size()));
      slowest.push_back(worst);
      final_err = ((g0.Inverse() * gN).p - last.p).norm();
    }
    std::sort(rates.begin(), rates.end());
    std::sort(slowest.begin(), slowest.end());
    std::sort(cpu_ms.begin(), cpu_ms.end());
    const double med = rates[rates.size() / 2];
    std::printf(
        "%-20s median %6.1f scans/s wall (%5.1f ms/scan), CPU %5.1f ms/scan, slowest scan "
        "%5.1f ms, final error %.3f m = %.2f %% of %.1f m\n",
        v.name, med, 1000.0 / med, cpu_ms[cpu_ms.size() / 2], slowest[slowest.size() / 2],
        final_err, 100.0 * final_err / dist, dist);
  }
  std::printf("PCL NDT and GICP on the same scans: pcl_bench (-DFUSEMAP_PCL_BENCH=ON)\n");
  if (sim_length > 0.0) RunSimulated(sim_length);
  return 0;
}
