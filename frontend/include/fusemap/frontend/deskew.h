// Deskew: every point of a sweep moved to the scan's reference time, from the lidar's motion
// over the sweep (IMU rotation + constant velocity, or constant velocity alone).
#pragma once

#include <Eigen/Core>
#include <vector>

#include "fusemap/core/sample_span.h"
#include "fusemap/core/se3.h"
#include "fusemap/core/types.h"

namespace fusemap::frontend {

/// The lidar's motion over one sweep as T_ref_t(dt): the lidar at time t_ref + dt seen from the
/// lidar at the reference time. Tabulated on a uniform grid over [dt_min, dt_max] and
/// interpolated (nlerp / lerp) between grid nodes.
class SweepMotion {
 public:
  /// No motion: deskewing leaves every point where it is.
  SweepMotion() = default;

  /// Constant velocity: v_l [m/s] and omega_l [rad/s] in the lidar frame at the reference time;
  /// T_ref_t(dt) = (Exp(omega dt), v dt).
  static SweepMotion ConstantVelocity(const Eigen::Vector3d& v_l, const Eigen::Vector3d& omega_l,
                                      double dt_min, double dt_max);

  /// Rotation from the gyro (mid-point integration of imu from t_ref_ns, bias removed, carried
  /// into the lidar frame by T_b_l), translation from the constant lidar velocity v_l. Samples
  /// must be time-ordered and should cover [t_ref + dt_min, t_ref + dt_max]; beyond the samples
  /// the nearest rate is held. With fewer than one sample, omega is zero.
  static SweepMotion FromImu(SampleSpan<ImuSample> imu, int64_t t_ref_ns, double dt_min,
                             double dt_max, const SE3& T_b_l, const Eigen::Vector3d& v_l,
                             const Eigen::Vector3d& gyro_bias = Eigen::Vector3d::Zero());

  SE3 At(double dt) const;
  bool IsIdentity() const { return nodes_.empty(); }

 private:
  double t0_ = 0.0, step_ = 1.0;
  std::vector<SE3> nodes_;
};

/// Per-point times of a KITTI HDL-64E sweep from each point's azimuth. The sensor spins
/// clockwise seen from above (azimuth decreasing in time) and the scan stamp is when it faces
/// forward (+x, azimuth 0), so dt = -atan2(y, x) / (2 pi) * period, in (-period/2, period/2].
/// Set `clockwise` false for a sensor spinning the other way. Sets has_point_times.
void AssignAzimuthTimes(LidarScan& scan, double period_s = 0.1, bool clockwise = true);

}  // namespace fusemap::frontend
