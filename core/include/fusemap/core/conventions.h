// fusemap's conventions, stated once (docs/math.md is the long form).
//
// Frames: w map/world (gravity along -z), b body = IMU, l lidar, o wheel odometry, a GNSS antenna,
// n local ENU. T_a_b maps points from b into a: p_a = T_a_b * p_b, so T_w_l = T_w_b * T_b_l.
//
// Key-frame state x = (p, R, v, b_a, b_g): p = p_w_b, R = R_w_b, v = v_w_b (world frame), the
// accelerometer and gyro biases in b.
//
// Error-state order everywhere (covariances, Jacobians, residuals): [dp, dtheta, dv, dba, dbg].
// Retraction: right perturbation on rotation, additive elsewhere:
//   p <- p + dp,  R <- R * Exp(dtheta),  v <- v + dv,  b_a <- b_a + dba,  b_g <- b_g + dbg.
//
// Quaternions: Eigen::Quaterniond, stored [x y z w] in parameter blocks (Eigen's memory layout).
// Files that write [w x y z] (EuRoC, ceres/rotation.h) are converted at the reader.
//
// Gravity g_w = (0, 0, -9.81) m/s^2 is an acceleration pointing down; an accelerometer at rest
// reads +9.81 along body-up.
//
// Noise: datasheet continuous-time densities. A sample of period dt has white-noise variance
// sigma^2 / dt; a bias random walk grows by variance sigma_b^2 * dt per step.
//
// Time: int64_t nanoseconds named t_ns for stamps; double seconds only for durations (dt).
#pragma once

#include <Eigen/Core>
#include <cstdint>

namespace fusemap {

/// Gravity in the world frame [m/s^2].
inline constexpr double kGravity = 9.81;
inline Eigen::Vector3d GravityW() { return {0.0, 0.0, -kGravity}; }

/// Offsets of the blocks of the 15-dim error state [dp, dtheta, dv, dba, dbg].
namespace es {
inline constexpr int kP = 0;
inline constexpr int kTheta = 3;
inline constexpr int kV = 6;
inline constexpr int kBa = 9;
inline constexpr int kBg = 12;
inline constexpr int kDim = 15;
}  // namespace es

/// Nanosecond stamps to seconds and back.
inline constexpr double NsToSec(int64_t t_ns) { return static_cast<double>(t_ns) * 1e-9; }
inline int64_t SecToNs(double t_s) {
  return static_cast<int64_t>(t_s * 1e9 + (t_s >= 0 ? 0.5 : -0.5));
}

}  // namespace fusemap
