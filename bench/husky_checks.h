// Checks of the Husky bag for husky_bench: what the fixes' residuals say about an antenna lever
// arm, and how well the fixes of the first 60 s can give the heading at all.
#pragma once

#include <Eigen/Core>
#include <cstdio>
#include <string>
#include <utility>
#include <vector>

#include "fusemap/core/trajectory.h"
#include "fusemap/io/sensor_log.h"

namespace fusemap {

struct AtFix {
  double t_s = 0.0;         ///< since the first fix
  Eigen::Vector2d fix, kf;  ///< ENU fix, interpolated key-frame position
  Eigen::Matrix3d R_w_b;    ///< the nearer key frame's rotation
};

/// Every fix inside the span of kf, with the key frames' position at its time (ENU at the first
/// fix).
std::vector<AtFix> AtFixes(const SensorLog& log, const Trajectory& kf);

/// 2-D rigid fit dst ~ R src + t (least squares, no scale).
struct Rigid2 {
  Eigen::Matrix2d R = Eigen::Matrix2d::Identity();
  Eigen::Vector2d t = Eigen::Vector2d::Zero();
  Eigen::Vector2d operator()(const Eigen::Vector2d& x) const { return R * x + t; }
};
Rigid2 FitRigid2(const std::vector<Eigen::Vector2d>& src, const std::vector<Eigen::Vector2d>& dst);

/// Fits the fixes' horizontal residuals against the every-fix key frames `kf` as R_w_b l plus a
/// constant offset (least squares) and prints l, the offset and the residual rms before / after.
void PrintLeverArm(const SensorLog& log, const Trajectory& kf);

/// The heading of a straight line fitted to the fixes of the first `until_s` seconds: its
/// standard deviation under a first-order Gauss-Markov error (per-axis sigma from the residuals
/// against `every_fix`, correlation time tau_s, white share white_share), and the rotation of
/// `until` (the run with those fixes only) against `every_fix` after until_s, which it causes.
void PrintHeadingLimit(const SensorLog& log, const Trajectory& every_fix, const Trajectory& until,
                       double until_s, double tau_s, double white_share);

// (a), (b), (c) again with one change each, measured for understanding (not defaults): every fix
// of the receiver (2.5 Hz) instead of at most 1 Hz, which the error state allows as it carries
// their correlation; and the IMU densities of the driving (second differences) on every axis
// instead of the standstill's, with the stated wheel noise.
template <typename RunCase>
void RunVariants(const std::pair<Eigen::Vector3d, Eigen::Vector3d>& driving, RunCase&& run_case) {
  const char* rate = "gnss:\n  rate_hz: 2.5\n";
  char noise[512];
  std::snprintf(noise, sizeof(noise),
                "noise:\n  from_log: false\n  from_rest: false\n  gyro_white: 0.00365\n  "
                "acc_white: 0.0179\n  wheel_speed: 0.01\n  wheel_lateral: 0.01\n  "
                "wheel_vertical: 0.01\n  gyro_white_xyz: [%.3g, %.3g, %.3g]\n  acc_white_xyz: "
                "[%.3g, %.3g, %.3g]\n",
                driving.first.x(), driving.first.y(), driving.first.z(), driving.second.x(),
                driving.second.y(), driving.second.z());
  if (driving.first.isZero()) noise[0] = 0;
  for (const std::string& base : {std::string(rate), std::string(noise)}) {
    if (base.empty()) continue;
    const bool r = base == rate;
    const std::string b = r ? base + "  use_until_s: 60\n" : base + "gnss:\n  use_until_s: 60\n";
    const std::string tag =
        r ? "a fix at every key frame (rate_hz 2.5)" : "IMU densities of the driving";
    run_case(("(a) " + tag).c_str(), base, "av");
    run_case(("(b) " + tag).c_str(), b, "bv");
    run_case(("(c) " + tag).c_str(), b + "factors:\n  imu: false\n", "cv");
  }
}

}  // namespace fusemap
