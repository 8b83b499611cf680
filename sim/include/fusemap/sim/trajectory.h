// The true motion of the body (IMU) frame: position and ZYX Euler angles (KITTI/OXTS convention,
// R_w_b = Rz(yaw) Ry(pitch) Rx(roll)) as six C2 cubic B-splines of time, so velocity,
// acceleration and body rate are analytic and the IMU they imply is exactly consistent.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <vector>

#include "fusemap/core/se3.h"
#include "fusemap/sim/spline.h"

namespace fusemap::sim {

/// The body state at one instant, with the derivatives the sensors need.
struct BodyState {
  Eigen::Vector3d p = Eigen::Vector3d::Zero();            ///< p_w_b [m]
  Eigen::Quaterniond q = Eigen::Quaterniond::Identity();  ///< R_w_b
  Eigen::Vector3d v = Eigen::Vector3d::Zero();            ///< v_w_b [m/s]
  Eigen::Vector3d a = Eigen::Vector3d::Zero();            ///< d v_w_b / dt [m/s^2]
  Eigen::Vector3d omega_b = Eigen::Vector3d::Zero();      ///< body rate, in b [rad/s]
  double roll = 0.0, pitch = 0.0, yaw = 0.0;              ///< [rad], yaw unwrapped
};

/// A dense sample of a motion to be fitted: time [s], position, Euler angles (yaw unwrapped).
struct MotionSample {
  double t = 0.0;
  Eigen::Vector3d p = Eigen::Vector3d::Zero();
  double roll = 0.0, pitch = 0.0, yaw = 0.0;
};

/// R_w_b from ZYX Euler angles.
Eigen::Quaterniond QuatFromRpy(double roll, double pitch, double yaw);
/// ZYX Euler angles (roll, pitch, yaw) of a rotation, yaw in (-pi, pi].
Eigen::Vector3d RpyFromQuat(const Eigen::Quaterniond& q);

/// The samples with yaw and pitch turned to the direction of travel, as for a car whose wheels
/// do not slip. The positions are fitted as Trajectory::Fit fits them (`knot_s`, second-
/// difference penalty `path_smoothing`) and replaced by that path's; its velocity at each sample
/// gives the heading (yaw) and the climb (pitch). Roll and the times are kept. Driving backwards
/// (the velocity more than 90 deg from the sample's yaw) turns the body against the velocity.
/// Below `full_speed_mps` the turn is blended towards the sample's own angles (a smooth step from
/// none at a fifth of it, where the velocity's direction means little, to all of it), so a
/// standstill keeps its pose. Yaw stays unwrapped. Fitting the result with a light smoothing
/// keeps the path and its heading together. Throws Error as Fit does, and on
/// full_speed_mps <= 0.
std::vector<MotionSample> HeadingFromMotion(const std::vector<MotionSample>& samples, double knot_s,
                                            double path_smoothing, double full_speed_mps = 2.0);

class Trajectory {
 public:
  Trajectory() = default;
  /// Fits the six splines to `samples` (strictly increasing t, >= 4 of them) with knot spacing
  /// `knot_s` [s] and second-difference penalty `smoothing`. Yaw must already be unwrapped.
  static Trajectory Fit(const std::vector<MotionSample>& samples, double knot_s, double smoothing);

  BodyState Eval(double t) const;
  /// Moves the whole curve by `offset` (every control point; B-splines sum to one).
  void Shift(const Eigen::Vector3d& offset);
  SE3 Pose(double t) const;  ///< T_w_b(t)

  double t_begin() const { return t_first_; }
  double t_end() const {
    return t_last_;
  }  ///< the last fitted sample (the spline may reach further)

 private:
  CubicBSpline x_, y_, z_, roll_, pitch_, yaw_;
  double t_first_ = 0.0, t_last_ = 0.0;
};

}  // namespace fusemap::sim
