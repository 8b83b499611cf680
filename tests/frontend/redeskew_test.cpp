// The re-deskew with the scan's own step (OdometryOptions::deskew_iterations). A lidar drives
// forward through a box room while pitching with a rate that swings with a 0.5 s period, so
// the rate changes between consecutive sweeps; each sweep's points are stamped by azimuth as
// a clockwise spinning sensor stamps them. The constant-velocity deskew takes the previous
// step's rate and bends every sweep by the rate's change; deskewing again with the rate of the
// step just registered bends it by less, and the poses follow the truth more closely.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>
#include <string>
#include <vector>

#include "fusemap/core/so3.h"
#include "fusemap/frontend/odometry.h"

namespace fusemap::frontend {
namespace {

constexpr double kPeriod = 0.1;      // sweep and scan interval [s]
constexpr double kSpeed = 2.0;       // forward [m/s]
constexpr double kPitchRate = 0.3;   // amplitude of the pitch rate [rad/s]
constexpr double kRatePeriod = 0.5;  // period of the pitch rate [s]
constexpr int kScans = 16;

// The lidar's true pose at t [s]: pitch rate kPitchRate sin(2 pi t / kRatePeriod) integrated
// from 0, forward at kSpeed from x = -2 m.
SE3 TruePose(double t) {
  const double w = 2.0 * M_PI / kRatePeriod;
  const double pitch = kPitchRate / w * (1.0 - std::cos(w * t));
  return SE3(so3::ExpQ(Eigen::Vector3d(0.0, pitch, 0.0)), Eigen::Vector3d(-2.0 + kSpeed * t, 0, 0));
}

// A room 20 x 16 x 6 m with two pillars, sampled anew for each scan.
std::vector<Eigen::Vector3d> Room(uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::vector<Eigen::Vector3d> pts;
  for (int i = 0; i < 5000; ++i) {
    pts.emplace_back(10.0 * u(rng), 8.0 * u(rng), -2.0);
    pts.emplace_back(10.0 * u(rng), 8.0 * u(rng), 4.0);
    pts.emplace_back(10.0, 8.0 * u(rng), 1.0 + 3.0 * u(rng));
    pts.emplace_back(-10.0, 8.0 * u(rng), 1.0 + 3.0 * u(rng));
    pts.emplace_back(10.0 * u(rng), 8.0, 1.0 + 3.0 * u(rng));
    pts.emplace_back(10.0 * u(rng), -8.0, 1.0 + 3.0 * u(rng));
    pts.emplace_back(4.0 + 0.5 * u(rng), 3.0, 1.0 + 3.0 * u(rng));
    pts.emplace_back(-3.0, -4.0 + 0.5 * u(rng), 1.0 + 3.0 * u(rng));
  }
  return pts;
}

// Scan k, stamped at k kPeriod, each point seen from the pose at its own time (azimuth times of
// a clockwise spin, stamp facing forward); the first scan is a snapshot (it is not deskewed).
LidarScan Scan(int k) {
  const double t_k = k * kPeriod;
  const SE3 T_k = TruePose(t_k);
  LidarScan s;
  s.t_ns = s.t_start_ns = s.t_end_ns = static_cast<int64_t>(k) * 100'000'000;
  s.has_point_times = true;
  for (const Eigen::Vector3d& p_w : Room(100 + static_cast<uint32_t>(k))) {
    const Eigen::Vector3d d = T_k.Inverse() * p_w;
    const double dt = k == 0 ? 0.0 : -std::atan2(d.y(), d.x()) / (2.0 * M_PI) * kPeriod;
    const Eigen::Vector3d p = TruePose(t_k + dt).Inverse() * p_w;
    LidarPoint lp;
    lp.x = static_cast<float>(p.x());
    lp.y = static_cast<float>(p.y());
    lp.z = static_cast<float>(p.z());
    lp.dt_s = static_cast<float>(dt);
    s.points.push_back(lp);
  }
  return s;
}

struct Errors {
  double rot_rms_deg = 0.0;  // RMS rotation error of the tracked scans' poses
  double pos_rms_m = 0.0;
  int tracked = 0;
};

Errors Track(const std::vector<LidarScan>& scans, int deskew_iterations) {
  OdometryOptions o;
  o.keep_keyframe_points = false;
  o.deskew_iterations = deskew_iterations;
  LidarOdometry odo(o, TruePose(0.0));
  Errors e;
  double rot = 0.0, pos = 0.0;
  for (size_t k = 0; k < scans.size(); ++k) {
    const OdometryStep step = odo.Process(scans[k]);
    if (step.status != ScanStatus::kTracked) continue;
    const SE3 err = TruePose(static_cast<double>(k) * kPeriod).Inverse() * step.T_w_l;
    rot += so3::LogQ(err.q).squaredNorm();
    pos += err.p.squaredNorm();
    ++e.tracked;
  }
  e.rot_rms_deg = std::sqrt(rot / std::max(1, e.tracked)) * 180.0 / M_PI;
  e.pos_rms_m = std::sqrt(pos / std::max(1, e.tracked));
  return e;
}

TEST(Redeskew, OwnStepRateBeatsTheLastStepsRate) {
  std::vector<LidarScan> scans;
  for (int k = 0; k < kScans; ++k) scans.push_back(Scan(k));
  const Errors before = Track(scans, 0);
  const Errors once = Track(scans, 1);
  const Errors twice = Track(scans, 2);
  RecordProperty("rot_rms_deg_0", std::to_string(before.rot_rms_deg));
  RecordProperty("rot_rms_deg_1", std::to_string(once.rot_rms_deg));
  RecordProperty("rot_rms_deg_2", std::to_string(twice.rot_rms_deg));
  std::printf("rotation RMS [deg] %.4f / %.4f / %.4f, position RMS [m] %.4f / %.4f / %.4f\n",
              before.rot_rms_deg, once.rot_rms_deg, twice.rot_rms_deg, before.pos_rms_m,
              once.pos_rms_m, twice.pos_rms_m);
  ASSERT_EQ(before.tracked, kScans - 1);
  ASSERT_EQ(once.tracked, kScans - 1);
  ASSERT_EQ(twice.tracked, kScans - 1);
  // The rate changes by up to 0.38 rad/s from one sweep to the next, the own step's rate
  // (centred half a scan earlier than the sweep) by half of that: at least 30 % less error.
  EXPECT_LT(once.rot_rms_deg, before.rot_rms_deg * 0.7);
  EXPECT_LT(twice.rot_rms_deg, before.rot_rms_deg * 0.7);
  EXPECT_LT(once.pos_rms_m, before.pos_rms_m * 1.05);
}

}  // namespace
}  // namespace fusemap::frontend
