// The Husky bag (IMU 30 Hz, wheel odometry 10 Hz, GPS 2.5 Hz, 395 s, no lidar) through
// `fusemap run` (RunPipeline) with its default configuration, which reads the noise densities
// from the bag's own message covariances and the per-axis IMU densities from its standstill
// (noise.from_rest):
//   (a) every fix;
//   (b) gnss.use_until_s: 60, the fixes of the first 60 s only, then IMU + wheel alone;
//   (c) as (b) without the IMU factor (wheel + gyro, factors.imu: false);
// the same three with the stated densities on every axis (noise.from_rest: false), and the bag's
// own wheel odometry (its integrated pose), aligned to the fixes of the same first 60 s. Prints
// the horizontal distance to the fixes: (a) over all of them, the others over those after 60 s,
// which (b) and (c) did not see; then an antenna lever arm fitted to the every-fix residuals
// and the heading the fixes of the first 60 s can give (husky_checks.h); the correlation time of
// the fixes' errors from the data (PrintFixCorrelation, iterated) and (a), (b) with
// gnss.correlation_time_s 0, that value and 10, 20, 30, 40 s (HUSKY_BENCH_TAU_S=X: 0, that value
// and X); then the IMU noise the bag shows at rest and while driving, and (a), (b), (c) with a fix
// at every key frame and with the driving's IMU densities (RunVariants).
//
//   husky_bench [BAG]      (default: <data>/rosbag/husky_outdoor_imu_wheel_gps.bag)
//   HUSKY_BENCH_LEVER_ONLY=1: the first six cases, the two checks and the IMU noise only
#include <nav_msgs/Odometry.h>
#include <rosbag/bag.h>
#include <rosbag/view.h>
#include <unistd.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "fusemap/core/conventions.h"
#include "fusemap/core/error.h"
#include "fusemap/io/geodetic.h"
#include "fusemap/io/rosbag_reader.h"
#include "fusemap/io/trajectory_io.h"
#include "fusemap/pipeline/config.h"
#include "fusemap/pipeline/run.h"
#include "fusemap/preintegration/rest_noise.h"
#include "husky_checks.h"

namespace fusemap {
namespace {

namespace fs = std::filesystem;
using Eigen::Vector2d;

struct OdomPose {
  int64_t t_ns;
  Vector2d p;
};

std::vector<OdomPose> ReadOdomPoses(const std::string& path, const std::string& topic) {
  rosbag::Bag bag(path, rosbag::bagmode::Read);
  rosbag::View view(bag, rosbag::TopicQuery(topic));
  std::vector<OdomPose> out;
  for (const rosbag::MessageInstance& m : view) {
    const auto o = m.instantiate<nav_msgs::Odometry>();
    if (!o) continue;
    out.push_back({static_cast<int64_t>(o->header.stamp.toNSec()),
                   Vector2d(o->pose.pose.position.x, o->pose.pose.position.y)});
  }
  std::sort(out.begin(), out.end(),
            [](const OdomPose& a, const OdomPose& b) { return a.t_ns < b.t_ns; });
  return out;
}

Vector2d OdomAt(const std::vector<OdomPose>& v, int64_t t) {
  auto it = std::lower_bound(v.begin(), v.end(), t,
                             [](const OdomPose& a, int64_t x) { return a.t_ns < x; });
  if (it == v.begin()) return v.front().p;
  if (it == v.end()) return v.back().p;
  const double s =
      static_cast<double>(t - (it - 1)->t_ns) / static_cast<double>(it->t_ns - (it - 1)->t_ns);
  return (1.0 - s) * (it - 1)->p + s * it->p;
}

struct Figures {
  size_t fixes = 0;
  double rms = 0, mean = 0, max = 0;
};

void Print(const char* name, const Figures& e, const std::string& extra = "") {
  std::printf("  %-46s rms %6.2f m  mean %6.2f m  max %6.2f m  (%zu fixes)%s\n", name, e.rms,
              e.mean, e.max, e.fixes, extra.c_str());
}

Figures FromJson(const nlohmann::json& j) {
  return {j["fixes"].get<size_t>(), j["rms_m"].get<double>(), j["mean_m"].get<double>(),
          j["max_m"].get<double>()};
}

nlohmann::json Run(const std::string& bag, const std::string& yaml, const std::string& name,
                   Trajectory* keyframes = nullptr) {
  const fs::path out = fs::temp_directory_path() /
                       ("fusemap_husky_bench_" + std::to_string(::getpid()) + "_" + name);
  pipeline::RunPipeline(pipeline::ParsePipelineConfig(yaml), bag, out.string());
  std::ifstream in(out / "report.json");
  nlohmann::json j = nlohmann::json::parse(in);
  if (keyframes) *keyframes = ReadTumTrajectory((out / "keyframes.tum").string());
  std::error_code ec;
  fs::remove_all(out, ec);
  return j;
}

// The correlation time of the fixes' errors, from the data: the horizontal residuals of the
// fixes against an every-fix key-frame trajectory (interpolated to each fix's time), their
// normalized autocorrelation (east and north pooled, mean removed) on the fixes' own spacing,
// and the first lag where it falls below 1/e (the e-folding time of a first-order Gauss-Markov
// process). The trajectory follows the fixes in part, which removes the slowest error, so this
// is a lower bound of the errors' correlation time.
double PrintFixCorrelation(const SensorLog& log, const Trajectory& kf, double* slow_share) {
  std::vector<Vector2d> e;
  for (const AtFix& a : AtFixes(log, kf)) e.push_back(a.fix - a.kf);
  if (e.size() < 20) return 0.0;
  Vector2d mean = Vector2d::Zero();
  for (const Vector2d& x : e) mean += x / static_cast<double>(e.size());
  const double dt = NsToSec(log.gnss.back().t_ns - log.gnss.front().t_ns) /
                    static_cast<double>(log.gnss.size() - 1);
  auto acf = [&](size_t lag) {
    double num = 0, den = 0;
    for (size_t k = 0; k < e.size(); ++k) {
      den += (e[k] - mean).squaredNorm();
      if (k + lag < e.size()) num += (e[k] - mean).dot(e[k + lag] - mean);
    }
    return num / den;
  };
  std::printf("fix residuals: %zu fixes %.2f s apart, autocorrelation", e.size(), dt);
  size_t fold = 0;
  for (size_t lag = 1; lag < e.size() / 2; ++lag) {
    const double r = acf(lag);
    if (lag % 10 == 0 || (fold == 0 && r < std::exp(-1.0))) {
      std::printf(" %.1f s: %.2f,", static_cast<double>(lag) * dt, r);
    }
    if (fold == 0 && r < std::exp(-1.0)) fold = lag;
    if (lag * dt > 60.0 && fold) break;
  }
  std::printf(" below 1/e at %.1f s\n", static_cast<double>(fold) * dt);
  // The white part: at one spacing a Gauss-Markov error keeps exp(-dt / tau) of its
  // correlation, so acf(1) / exp(-dt / tau) is the slow part's share of the residual variance.
  if (fold > 0) {
    *slow_share = acf(1) / std::exp(-dt / (static_cast<double>(fold) * dt));
    std::printf("fix residuals: acf at %.2f s %.3f, slow share of the variance %.2f\n", dt, acf(1),
                *slow_share);
  }
  return static_cast<double>(fold) * dt;
}

// The IMU noise of the bag: the standstill's per-axis densities (what noise.from_rest takes),
// and the white part at rest and while driving from second differences, which cancel a signal
// that is smooth over 3 samples (var(x[k+1] - 2 x[k] + x[k-1]) = 6 sigma^2 for white noise).
// Returns the driving densities (the per-sample white part times sqrt(dt), gyro then
// accelerometer, x y z), or zeros without a standstill.
std::pair<Eigen::Vector3d, Eigen::Vector3d> PrintImuNoise(const SensorLog& log) {
  const RestNoise r = EstimateRestNoise(log.imu, log.wheel);
  std::pair<Eigen::Vector3d, Eigen::Vector3d> driving{Eigen::Vector3d::Zero(),
                                                      Eigen::Vector3d::Zero()};
  if (!r.found) {
    std::printf("no standstill of 5 s or more\n");
    return driving;
  }
  const int64_t t0 = log.imu.front().t_ns;
  std::printf(
      "standstill %.1f-%.1f s, %zu samples: gyro density %.3g %.3g %.3g rad/s/sqrt(Hz), "
      "acc density %.3g %.3g %.3g m/s^2/sqrt(Hz) (x y z); gyro mean %.3g %.3g %.3g rad/s\n",
      NsToSec(r.t_start_ns - t0), NsToSec(r.t_end_ns - t0), r.samples, r.gyro_white.x(),
      r.gyro_white.y(), r.gyro_white.z(), r.acc_white.x(), r.acc_white.y(), r.acc_white.z(),
      r.gyro_mean.x(), r.gyro_mean.y(), r.gyro_mean.z());
  for (int rest = 1; rest >= 0; --rest) {
    Eigen::Vector3d g = Eigen::Vector3d::Zero(), a = Eigen::Vector3d::Zero();
    size_t n = 0;
    for (size_t k = 1; k + 1 < log.imu.size(); ++k) {
      const int64_t t = log.imu[k].t_ns;
      if ((t >= r.t_start_ns && t <= r.t_end_ns) != (rest == 1)) continue;
      g += (log.imu[k + 1].gyro - 2.0 * log.imu[k].gyro + log.imu[k - 1].gyro).cwiseAbs2();
      a += (log.imu[k + 1].acc - 2.0 * log.imu[k].acc + log.imu[k - 1].acc).cwiseAbs2();
      ++n;
    }
    g = (g / (6.0 * static_cast<double>(n))).cwiseSqrt();
    a = (a / (6.0 * static_cast<double>(n))).cwiseSqrt();
    std::printf(
        "white part per sample %s: gyro %.4f %.4f %.4f rad/s, acc %.4f %.4f %.4f m/s^2 "
        "(%zu samples)\n",
        rest ? "at rest      " : "while driving", g.x(), g.y(), g.z(), a.x(), a.y(), a.z(), n);
    if (rest == 0) {
      const double dt = NsToSec(log.imu.back().t_ns - log.imu.front().t_ns) /
                        static_cast<double>(log.imu.size() - 1);
      driving = {g * std::sqrt(dt), a * std::sqrt(dt)};
    }
  }
  return driving;
}

int Main(int argc, char** argv) {
  const std::string path =
      argc > 1 ? argv[1]
               : std::string(FUSEMAP_DATA_DIR) + "/rosbag/husky_outdoor_imu_wheel_gps.bag";
  std::printf("husky bench: %s\n", path.c_str());
  struct Case {
    const char* name;
    const char* yaml;
    const char* slug;
  };
  const Case cases[] = {
      {"(a) GNSS + IMU + wheel, every fix", "", "a"},
      {"(b) GNSS 0-60 s, then IMU + wheel", "gnss:\n  use_until_s: 60\n", "b"},
      {"(c) GNSS 0-60 s, then gyro + wheel, no IMU",
       "gnss:\n  use_until_s: 60\nfactors:\n  imu: false\n", "c"},
      {"(a') as (a), stated noise on every axis", "noise:\n  from_rest: false\n", "a'"},
      {"(b') as (b), stated noise on every axis",
       "noise:\n  from_rest: false\ngnss:\n  use_until_s: 60\n", "b'"},
      {"(c') as (c), stated noise on every axis",
       "noise:\n  from_rest: false\ngnss:\n  use_until_s: 60\nfactors:\n  imu: false\n", "c'"}};
  RosbagOptions opt;
  opt.select_by_type = true;
  const SensorLog log = ReadRosbag(path, opt);
  double b_rms = 0.0, c_rms = 0.0;
  auto run_case = [&](const char* name, const std::string& yaml, const std::string& slug) {
    const nlohmann::json j = Run(path, yaml, slug[1] ? slug.substr(0, 1) + "s" : slug);
    const nlohmann::json& d = j["gnss_fix_distance"];
    const Figures f = FromJson(slug[0] == 'a' ? d["all_good_fixes"] : d["unused_fixes"]);
    char extra[160];
    std::snprintf(extra, sizeof(extra), "; %d key frames, %d GNSS factors, encoder scale %.4f",
                  j["counts"]["keyframes"].get<int>(), j["counts"]["gnss_factors"].get<int>(),
                  j.value("wheel_scale", 1.0));
    Print(name, f, extra);
    return f.rms;
  };
  for (const Case& c : cases) {
    const double rms = run_case(c.name, c.yaml, c.slug);
    if (std::string(c.slug) == "b") b_rms = rms;
    if (std::string(c.slug) == "c") c_rms = rms;
  }
  // The correlation time from the data: start from independent fixes, take the 1/e time of the
  // residuals' autocorrelation against (a) solved with the current value, and repeat until it
  // settles (the residuals against a solution that follows the fixes less show more of their
  // slow error). Then (a) and (b) with it, and with fixed values to show the sensitivity.
  double tau = 0.0, share = 0.0;
  Trajectory kf;
  Trajectory kf_60;
  Run(path, "", "lever", &kf);
  Run(path, "gnss:\n  use_until_s: 60\n", "heading", &kf_60);
  PrintLeverArm(log, kf);
  PrintHeadingLimit(log, kf, kf_60, 60.0, 14.4, 0.01);  // the default error state's figures
  if (std::getenv("HUSKY_BENCH_LEVER_ONLY")) {
    PrintImuNoise(log);
    return 0;
  }
  for (int it = 0; it < 8; ++it) {
    char yaml[128];
    std::snprintf(yaml, sizeof(yaml),
                  "gnss:\n  correlation_time_s: %.1f\n  correlated_fraction: 0\n", tau);
    Run(path, yaml, "tau", &kf);
    std::printf("correlation_time_s %4.1f: ", tau);
    const double next = PrintFixCorrelation(log, kf, &share);
    if (std::abs(next - tau) < 0.5) break;
    tau = next;
  }
  std::printf("correlation time from the data: %.1f s, slow share %.2f\n", tau, share);
  const char* tau_env = std::getenv("HUSKY_BENCH_TAU_S");
  std::vector<double> taus = {0.0, tau};
  if (tau_env) {
    taus.push_back(std::atof(tau_env));
  } else {
    taus.insert(taus.end(), {10.0, 20.0, 30.0, 40.0});
  }
  for (double t : taus) {
    char yaml[160], name[80];
    for (const char* which : {"a", "b"}) {
      std::snprintf(yaml, sizeof(yaml),
                    "gnss:\n  correlation_time_s: %.1f\n  correlated_fraction: 0\n%s", t,
                    which[0] == 'b' ? "  use_until_s: 60\n" : "");
      std::snprintf(name, sizeof(name), "(%s) with gnss.correlation_time_s: %.1f", which, t);
      run_case(name, yaml, std::string(which) + "t");
    }
  }
  // The error in the state (gnss.correlated_fraction) with the data's figures.
  for (const char* which : {"a", "b"}) {
    char yaml[160], name[96];
    std::snprintf(yaml, sizeof(yaml),
                  "gnss:\n  correlation_time_s: %.1f\n  correlated_fraction: %.2f\n%s", tau,
                  std::min(share, 0.99), which[0] == 'b' ? "  use_until_s: 60\n" : "");
    std::snprintf(name, sizeof(name), "(%s) error state, tau %.1f s, fraction %.2f", which, tau,
                  std::min(share, 0.99));
    run_case(name, yaml, std::string(which) + "s");
  }

  // The bag's own wheel odometry, aligned on the fixes of the first 60 s.
  std::string odom_topic;
  for (const BagTopicInfo& t : ReadBagInfo(path).topics) {
    if (t.type == "nav_msgs/Odometry") odom_topic = t.topic;
  }
  const std::vector<OdomPose> odom = ReadOdomPoses(path, odom_topic);
  const Geodetic origin{log.gnss[0].lat_deg, log.gnss[0].lon_deg, log.gnss[0].alt_m};
  const int64_t t60 = log.gnss[0].t_ns + SecToNs(60.0);
  std::vector<Vector2d> src, dst;
  for (const GnssFix& g : log.gnss) {
    if (g.t_ns > t60) break;
    src.push_back(OdomAt(odom, g.t_ns));
    dst.push_back(GeodeticToEnu(origin, {g.lat_deg, g.lon_deg, g.alt_m}).head<2>());
  }
  const Rigid2 align = FitRigid2(src, dst);
  Figures w;
  for (const GnssFix& g : log.gnss) {
    if (g.t_ns <= t60) continue;
    const Vector2d fix = GeodeticToEnu(origin, {g.lat_deg, g.lon_deg, g.alt_m}).head<2>();
    const double e = (align(OdomAt(odom, g.t_ns)) - fix).norm();
    w.rms += e * e;
    w.mean += e;
    w.max = std::max(w.max, e);
    ++w.fixes;
  }
  w.rms = std::sqrt(w.rms / static_cast<double>(w.fixes));
  w.mean /= static_cast<double>(w.fixes);
  Print("bag wheel odometry (aligned on 0-60 s)", w);
  std::printf("(b) beats the bag's wheel odometry (rms): %s (%.2f vs %.2f m)\n",
              b_rms < w.rms ? "yes" : "NO", b_rms, w.rms);
  std::printf("(b) no worse than (c), wheel + gyro (rms): %s (%.2f vs %.2f m)\n",
              b_rms <= c_rms ? "yes" : "NO", b_rms, c_rms);
  const auto driving = PrintImuNoise(log);
  RunVariants(driving, run_case);
  return 0;
}

}  // namespace
}  // namespace fusemap

int main(int argc, char** argv) {
  try {
    return fusemap::Main(argc, argv);
  } catch (const fusemap::Error& e) {
    std::fprintf(stderr, "husky_bench: error: %s\n", e.what());
    return 2;
  }
}
