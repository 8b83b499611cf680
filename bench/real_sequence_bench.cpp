// The front end on a folder of real key-frame scans (Scans/NNNNNN.pcd, times.txt) with a peer's
// poses beside them (optimized_poses.txt, odom_poses.txt: KITTI 3x4 per scan). Lidar odometry
// with its defaults (deskew off: the scans are already motion-compensated), then the pipeline's
// back end (prior, lidar odometry, loop closure); prints the share of scans used, the skipped
// scans by reason, the segments, APE of the odometry and of the optimized key frames against the
// peer's optimized poses (SE(3)-aligned), the loop gap (first to last key frame) and the map
// sharpness of the same scans placed by fusemap's and by the peer's poses; first, where the
// peer's route revisits itself (what a loop closure could find).
//
//   real_sequence_bench FOLDER [--prior] [--no-backend] [--no-place] [--no-prior-gate]
//                       [--no-spread] [--degeneracy X] [--rotation-first X]
//                       [--verbose]
//     --prior: odom_poses.txt as the odometry prior of every scan (the prediction of the front
//              end, and odometry factors between key frames in the back end, as `fusemap run
//              --odometry` does)
//     --no-place: with --prior, a scan that fails to register is skipped (odometry.place_by_prior
//                 false) rather than placed by the prior
//     --no-prior-gate: with --prior, a registration is not checked against the prior's noise
//     --no-spread: with --prior, the lidar factors as registered (odometry_prior.lidar_spread
//                  false)
//     --degeneracy X: odometry.degeneracy_threshold (default: the front end's)
//     --rotation-first X: odometry.rotation_first_distance (default: the front end's; 0 off)
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <limits>
#include <map>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "fusemap/core/conventions.h"
#include "fusemap/core/so3.h"
#include "fusemap/eval/evaluate.h"
#include "fusemap/eval/map_sharpness.h"
#include "fusemap/frontend/keyframe_store.h"
#include "fusemap/frontend/odometry.h"
#include "fusemap/io/pcd.h"
#include "fusemap/io/trajectory_io.h"
#include "graph_session.h"
#include "odometry_prior.h"

using namespace fusemap;

namespace {

std::vector<SE3> Poses(const Trajectory& t) {
  std::vector<SE3> out;
  for (const Eigen::Matrix4d& m : t.T_w_b) {
    out.emplace_back(Eigen::Quaterniond(Eigen::Matrix3d(m.topLeftCorner<3, 3>())).normalized(),
                     Eigen::Vector3d(m.topRightCorner<3, 1>()));
  }
  return out;
}

Trajectory Stamped(const std::vector<int64_t>& t_ns, const std::vector<SE3>& poses) {
  Trajectory t;
  t.source = "poses";
  t.t_ns = t_ns;
  for (const SE3& T : poses) {
    Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
    m.topLeftCorner<3, 3>() = T.R();
    m.topRightCorner<3, 1>() = T.p;
    t.T_w_b.push_back(m);
  }
  return t;
}

double Ape(const std::vector<int64_t>& t_ns, const std::vector<SE3>& ref,
           const std::vector<SE3>& est) {
  if (est.size() < 3) return -1.0;
  eval::EvalOptions o;
  o.kitti_metric = false;
  o.max_diff_s = 1e-6;
  return eval::Evaluate(Stamped(t_ns, ref), Stamped(t_ns, est), o).ape.stats.rmse;
}

std::vector<Eigen::Vector3d> Xyz(const LidarScan& s) {
  std::vector<Eigen::Vector3d> out;
  for (const LidarPoint& p : s.points) {
    if (std::isfinite(p.x) && std::isfinite(p.y) && std::isfinite(p.z))
      out.emplace_back(p.x, p.y, p.z);
  }
  return out;
}

// Where the peer's route revisits itself: the closest pair of scans more than 50 apart, and
// how many scans have an older one (more than 50 before) within 15 m.
void PrintRevisits(const std::vector<SE3>& peer) {
  double best = std::numeric_limits<double>::infinity();
  size_t bi = 0, bj = 0;
  int within = 0;
  for (size_t i = 51; i < peer.size(); ++i) {
    bool near = false;
    for (size_t j = 0; j + 50 < i; ++j) {
      const double d = (peer[i].p - peer[j].p).norm();
      near = near || d < 15.0;
      if (d < best) {
        best = d;
        bi = i;
        bj = j;
      }
    }
    within += near ? 1 : 0;
  }
  if (bi == 0) return;
  std::printf(
      "revisits in the peer's poses: closest scans more than 50 apart %zu and %zu, %.1f m; %d "
      "scans within 15 m of one more than 50 before\n",
      bj, bi, best, within);
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) {
    std::fprintf(stderr, "usage: real_sequence_bench FOLDER [--prior] [--no-backend]\n");
    return 2;
  }
  std::setvbuf(stdout, nullptr, _IOLBF, 0);  // figures survive an interrupted run
  const std::string dir = argv[1];
  bool use_prior = false, backend_on = true, verbose = false, prior_gate = true, spread = true;
  frontend::OdometryOptions oo;
  for (int i = 2; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--degeneracy" && i + 1 < argc) oo.degeneracy_threshold = std::atof(argv[++i]);
    if (a == "--rotation-first" && i + 1 < argc) {
      oo.rotation_first_distance = std::atof(argv[++i]);
    }
    if (a == "--prior") use_prior = true;
    if (a == "--no-backend") backend_on = false;
    if (a == "--no-place") oo.place_by_prior = false;
    if (a == "--no-prior-gate") prior_gate = false;
    if (a == "--no-spread") spread = false;
    if (a == "--verbose") verbose = true;
  }
  std::vector<int64_t> t_ns;
  {
    std::ifstream in(dir + "/times.txt");
    double t = 0.0;
    while (in >> t) t_ns.push_back(static_cast<int64_t>(std::llround(t * 1e9)));
  }
  const std::vector<SE3> peer = Poses(ReadKittiTrajectory(dir + "/optimized_poses.txt"));
  const std::vector<SE3> prior = Poses(ReadKittiTrajectory(dir + "/odom_poses.txt"));
  const size_t n = t_ns.size();
  if (n == 0 || peer.size() != n || prior.size() != n) {
    std::fprintf(stderr, "%s: %zu stamps, %zu optimized and %zu odometry poses\n", dir.c_str(), n,
                 peer.size(), prior.size());
    return 2;
  }
  std::vector<LidarScan> scans(n);
  size_t points = 0;
  for (size_t i = 0; i < n; ++i) {
    char name[32];
    std::snprintf(name, sizeof(name), "/Scans/%06zu.pcd", i);
    scans[i] = ReadPcd(dir + name);
    scans[i].t_ns = scans[i].t_start_ns = scans[i].t_end_ns = t_ns[i];
    points += scans[i].points.size();
  }
  PrintRevisits(peer);
  std::printf(
      "%s: %zu scans, %.0f points per scan, prior %s, degeneracy threshold %g, rotation-first "
      "distance %g m\n",
      dir.c_str(), n, static_cast<double>(points) / static_cast<double>(n),
      use_prior ? "on" : "off", oo.degeneracy_threshold, oo.rotation_first_distance);

  oo.deskew = false;
  oo.keep_keyframe_points = false;
  if (prior_gate) {  // the prior's noise as `fusemap run` gives it (odometry_prior)
    const pipeline::OdometryPriorConfig prior_noise;
    oo.prior_sigma_translation = prior_noise.sigma_translation_m;
    oo.prior_sigma_rotation_deg = prior_noise.sigma_rotation_deg;
  }
  frontend::LidarOdometry odo(oo);
  pipeline::PipelineConfig config;
  config.factors.imu = config.factors.gnss = config.factors.wheel = false;
  config.factors.loop = backend_on;
  config.factors.odometry = use_prior;
  SensorLog log;
  pipeline::SessionContext ctx;
  ctx.config = &config;
  ctx.log = &log;
  ctx.has_odometry_prior = use_prior;
  frontend::KeyFrameCloudStore store;
  ctx.cloud_points = [&store](int k) { return store.Points(k); };
  pipeline::GraphSession session(ctx, config.factors);

  std::vector<int64_t> used_t;
  std::vector<SE3> used_est, used_peer;
  std::vector<size_t> kf_scan;
  std::map<std::string, int> reasons;
  pipeline::LidarPriorSpread prior_spread;  // as `fusemap run --odometry` (lidar_spread)
  size_t prior_kf_scan = 0;
  for (size_t i = 0; i < n; ++i) {
    frontend::OdometryStep s = odo.Process(scans[i], {}, use_prior ? &prior[i] : nullptr);
    if (verbose) {
      const SE3 rel = (i > 0 ? peer[i - 1].Inverse() * peer[i] : SE3());
      if (s.status != frontend::ScanStatus::kSkipped && !used_est.empty()) {
        const SE3 e = (used_peer.back().Inverse() * peer[i]).Inverse() *
                      (used_est.back().Inverse() * s.T_w_l);
        const SE3 own = used_est.back().Inverse() * s.T_w_l;
        std::printf(
            "    step error vs peer: %.3f m %.2f deg (step %.3f m, error in step frame %.2f %.2f "
            "%.2f)\n",
            e.p.norm(), so3::LogQ(e.q).norm() * 180.0 / M_PI, own.p.norm(), e.p.x(), e.p.y(),
            e.p.z());
      }
      std::printf(
          "%3zu st%d w%d src %5zu vox %.2f map %.2f gate %.2f inl %5d ov %.2f fit %.3f it %2d conv "
          "%d "
          "cond %.1e ev %.4f deg %d retry %d seg %d | peer step %.2f m %.1f deg dt %.2f s\n",
          i, static_cast<int>(s.status), static_cast<int>(s.warning), s.num_source, s.source_voxel,
          odo.local_map().options().voxel_size, s.threshold, s.registration.num_inliers,
          s.registration.overlap, s.registration.fitness, s.registration.iterations,
          s.registration.converged ? 1 : 0, s.registration.conditioning,
          s.registration.min_scaled_eigenvalue, s.num_degenerate, s.retried ? 1 : 0, s.segment,
          rel.p.norm(), so3::LogQ(rel.q).norm() * 180.0 / M_PI,
          i > 0 ? NsToSec(t_ns[i] - t_ns[i - 1]) : 0.0);
    }
    if (s.status == frontend::ScanStatus::kSkipped) {
      ++reasons[frontend::ToString(s.warning)];
    } else {
      used_t.push_back(s.t_ns);
      used_est.push_back(s.T_w_l);
      used_peer.push_back(peer[i]);
    }
    if (!verbose && (i + 1) % 50 == 0) {
      std::printf("  %zu scans, %zu used\n", i + 1, used_t.size());
    }
    if (s.keyframe) {
      const frontend::KeyFrame& kf = odo.keyframes().back();
      store.Put(static_cast<int>(kf_scan.size()), std::move(s.keyframe_points));
      pipeline::KeyFrameInput in;
      in.t_ns = kf.t_ns;
      in.odo_body = kf.T_w_l;
      in.T_prev_this = kf.T_prev_this;
      in.information = kf.information;
      in.placed_by_prior = kf.placed_by_prior;
      in.odometry.push_back({kf.t_ns, kf.T_w_l.q, kf.T_w_l.p});
      if (use_prior) in.prior_T_w_l = prior[i];
      if (use_prior && spread && !kf_scan.empty() && !kf.placed_by_prior) {
        const SE3 prior_step = prior[prior_kf_scan].Inverse() * prior[i];
        if (const std::optional<Vector6d> d = prior_spread.Add(kf.T_prev_this, prior_step)) {
          in.T_prev_this = prior_spread.Correct(prior_step, *d);
          in.information =
              prior_spread.Widen(kf.information, config.noise.lidar_covariance_scale, *d)
                  .value_or(kf.information);
        }
      }
      prior_kf_scan = i;
      if (backend_on) session.AddKeyFrame(in);
      kf_scan.push_back(i);
    }
  }
  const frontend::OdometryWarnings& w = odo.warnings();
  std::printf("used %zu of %zu scans (%.1f %%), %zu key frames, %d segments\n", used_t.size(), n,
              100.0 * static_cast<double>(used_t.size()) / static_cast<double>(n), kf_scan.size(),
              w.segments);
  for (const auto& [why, count] : reasons) std::printf("  skipped: %4d  %s\n", count, why.c_str());
  std::printf("  placed by the prior, not registered: %d (registered: %zu of %zu, %.1f %%)\n",
              w.placed_by_prior, used_t.size() - static_cast<size_t>(w.placed_by_prior), n,
              100.0 * static_cast<double>(used_t.size() - static_cast<size_t>(w.placed_by_prior)) /
                  static_cast<double>(n));
  std::printf("  retries that rescued a scan: %d\n", w.recovered);
  std::printf("  rotation-first solves that replaced the first result: %d\n", w.rotation_first);
  std::printf("  tracked scans with degenerate directions: %d\n", w.degenerate);
  std::printf("odometry APE vs peer optimized (SE(3)-aligned, %zu poses): %.3f m\n", used_t.size(),
              Ape(used_t, used_peer, used_est));

  std::vector<SE3> kf_est, kf_peer;
  std::vector<int64_t> kf_t;
  if (backend_on && session.graph().NumKeyFrames() >= 2) {
    session.Finish();
    for (const StampedPose& p : session.Trajectory()) kf_est.emplace_back(p.q, p.p);
    const frontend::LoopStats& ls = session.loop_stats();
    std::printf(
        "back end: %d loops (%d candidates; rejected: %d registration, %d fitness, %d overlap, "
        "%d drift)\n",
        session.loops(), ls.candidates, ls.rejected_registration, ls.rejected_fitness,
        ls.rejected_overlap, ls.rejected_drift);
  } else {
    for (const frontend::KeyFrame& kf : odo.keyframes()) kf_est.push_back(kf.T_w_l);
  }
  for (size_t k = 0; k < kf_scan.size(); ++k) {
    kf_t.push_back(t_ns[kf_scan[k]]);
    kf_peer.push_back(peer[kf_scan[k]]);
  }
  if (kf_est.size() >= 3) {
    std::printf("key frames APE vs peer optimized (SE(3)-aligned, %zu): %.3f m\n", kf_est.size(),
                Ape(kf_t, kf_peer, kf_est));
    std::printf("first to last key frame: fusemap %.3f m, peer %.3f m (scans %zu and %zu)\n",
                (kf_est.front().Inverse() * kf_est.back()).p.norm(),
                (kf_peer.front().Inverse() * kf_peer.back()).p.norm(), kf_scan.front(),
                kf_scan.back());
    std::vector<std::vector<Eigen::Vector3d>> clouds;
    for (size_t k : kf_scan) clouds.push_back(Xyz(scans[k]));
    for (double voxel : {0.5, 1.0}) {
      eval::MapSharpnessOptions mo;
      mo.voxel_size = voxel;
      const eval::MapSharpness a = eval::ComputeMapSharpness(clouds, kf_est, mo);
      const eval::MapSharpness b = eval::ComputeMapSharpness(clouds, kf_peer, mo);
      std::printf(
          "map sharpness, %zu key-frame scans, %.1f m voxels: fusemap %.4f m (%zu voxels), "
          "peer %.4f m (%zu voxels)\n",
          clouds.size(), voxel, a.mean_thickness, a.voxels, b.mean_thickness, b.voxels);
    }
  }
  return 0;
}
