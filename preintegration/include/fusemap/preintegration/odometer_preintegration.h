// Wheel-encoder + gyro pre-integration between two key frames (docs/math.md, "Wheel encoder +
// gyro pre-integration"): mid-point integration of the rotation dR (gyro) and the position alpha
// (encoder forward speed carried into b through R_b_o and the lever arm p_b_o), the 9x9
// covariance of [dalpha, dtheta, dbg] (with the gyro's scale-factor uncertainty when set), the
// gyro-bias Jacobians and the Jacobian of alpha with
// respect to an encoder scale factor s (the true forward speed is s times the measured one).
//
// Velocity of the body from the encoder, in b: the odometry frame o moves along its own x axis
// with speed s*u (u measured), with small lateral / vertical speeds as noise (the vehicle
// constraint); b sits at -p_b_o from o on the same rigid body, so
//     v^b = R_b_o [s u + n_x, n_y, n_z]^T + [p_b_o]x (omega - b_g).
// alpha is affine in s, so the scale correction below is exact; the bias correction is first
// order, with re-integration past a threshold (as for the IMU).
//
// Noise: continuous-time densities. As for the IMU pre-integration, every raw sample enters two
// mid-point steps with weight 1/2, so the per-step noises carry 2 sigma^2 / dt (checked by the
// Monte-Carlo test in tests/preintegration).
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <string>
#include <vector>

#include "fusemap/core/sample_span.h"
#include "fusemap/core/se3.h"
#include "fusemap/core/types.h"
#include "fusemap/preintegration/imu_noise.h"

namespace fusemap {

using Matrix9d = Eigen::Matrix<double, 9, 9>;
using Vector9d = Eigen::Matrix<double, 9, 1>;

/// Error-state offsets of the odometer pre-integration [dalpha, dtheta, dbg].
namespace odo {
inline constexpr int kP = 0;
inline constexpr int kTheta = 3;
inline constexpr int kBg = 6;
}  // namespace odo

struct OdometerNoise {
  double speed = 0.02;           ///< sigma_vx [m/s/sqrt(Hz)] encoder forward-speed white noise
  double lateral = 0.005;        ///< sigma_vy [m/s/sqrt(Hz)] sideways slip (vehicle constraint)
  double vertical = 0.005;       ///< sigma_vz [m/s/sqrt(Hz)] vertical motion (vehicle constraint)
  double gyro_white = 1.7e-4;    ///< sigma_g  [rad/s/sqrt(Hz)]
  double gyro_bias_rw = 2.0e-5;  ///< sigma_bg [rad/s^2/sqrt(Hz)]
  /// Per-axis gyro white noise (x, y, z of b); all zero: gyro_white on every axis.
  Eigen::Vector3d gyro_white_xyz = Eigen::Vector3d::Zero();
  /// Per-axis gyro scale-factor uncertainty (1 sigma, dimensionless; ImuNoise::gyro_scale_sigma);
  /// 0 leaves it out of the covariance.
  double gyro_scale_sigma = 0.0;

  /// Throws ConfigError naming the field when a density is not finite and positive, or the
  /// scale sigma not finite and in [0, kMaxScaleSigma].
  void Validate(const std::string& prefix = "wheel.noise") const;
};

/// One synchronized sample: gyro rate in b [rad/s] and measured forward speed of o [m/s].
struct OdometerSample {
  int64_t t_ns = 0;
  Eigen::Vector3d gyro = Eigen::Vector3d::Zero();
  double speed = 0.0;
};

/// The odometer samples of [t_i_ns, t_j_ns] at the gyro stamps, the first and last interpolated
/// to exactly t_i_ns and t_j_ns, the encoder speed linearly interpolated to each stamp. Both
/// streams must be strictly increasing and cover the interval; gaps above max_gap_s in either
/// stream are rejected. Throws Error naming the times otherwise.
std::vector<OdometerSample> SliceOdometer(SampleSpan<ImuSample> imu,
                                          const std::vector<WheelSpeed>& wheel, int64_t t_i_ns,
                                          int64_t t_j_ns, double max_gap_s = 0.5);

class OdometerPreintegration {
 public:
  /// An empty interval at linearisation gyro bias bg and scale s. T_b_o is the wheel-odometry
  /// frame in the body frame (rotation R_b_o, lever arm p_b_o). Noise is validated.
  OdometerPreintegration(const OdometerNoise& noise, const SE3& T_b_o, const Eigen::Vector3d& bg,
                         double scale = 1.0, double reintegrate_gyro = 0.005);

  /// Pre-integrates `samples` (sliced to the interval, at least two, strictly increasing).
  static OdometerPreintegration FromSamples(const std::vector<OdometerSample>& samples,
                                            const OdometerNoise& noise, const SE3& T_b_o,
                                            const Eigen::Vector3d& bg, double scale = 1.0);

  /// Appends one sample; from the second one on, integrates the step from the previous one.
  void Add(const OdometerSample& sample);

  /// Re-integrates the stored samples at a new linearisation point.
  void Reintegrate(const Eigen::Vector3d& bg, double scale);
  /// Re-integrates when bg moved more than the threshold from the linearisation bias.
  bool ReintegrateIfNeeded(const Eigen::Vector3d& bg, double scale);

  double dt() const { return dt_; }
  int64_t t_start_ns() const { return samples_.empty() ? 0 : samples_.front().t_ns; }
  int64_t t_end_ns() const { return samples_.empty() ? 0 : samples_.back().t_ns; }
  const Eigen::Vector3d& alpha() const { return alpha_; }    ///< R_w_bi^T (p_w_bj - p_w_bi)
  const Eigen::Quaterniond& delta_q() const { return dq_; }  ///< R_w_bi^T R_w_bj
  const Eigen::Vector3d& lin_bg() const { return bg_; }
  double lin_scale() const { return scale_; }
  /// Of [dalpha, dtheta, dbg]; with a gyro scale sigma, plus its consider term (math.md).
  Matrix9d covariance() const;
  const OdometerNoise& noise() const { return noise_; }
  const SE3& T_b_o() const { return T_b_o_; }
  const std::vector<OdometerSample>& samples() const { return samples_; }
  /// Distance travelled by o according to the encoder at the linearisation scale [m].
  double distance() const { return distance_; }

  const Eigen::Matrix3d& d_alpha_d_bg() const { return d_alpha_d_bg_; }
  const Eigen::Matrix3d& d_theta_d_bg() const { return d_theta_d_bg_; }
  const Eigen::Vector3d& d_alpha_d_scale() const { return d_alpha_d_scale_; }
  /// d alpha / d s_g and d theta / d s_g, s_g the per-axis gyro scale errors (true rate
  /// (m - b) - s_g (.) (m - b) to first order); tracked only while gyro_scale_sigma > 0.
  const Eigen::Matrix3d& d_alpha_d_gyro_scale() const { return d_alpha_d_sg_; }
  const Eigen::Matrix3d& d_theta_d_gyro_scale() const { return d_theta_d_sg_; }

  // ---- corrections to another bias / scale ---------------------------------------------
  Eigen::Vector3d CorrectedAlpha(const Eigen::Vector3d& bg, double scale) const;
  Eigen::Quaterniond CorrectedDeltaQ(const Eigen::Vector3d& bg) const;

  /// [r_p, r_theta] of math.md for body poses T_w_bi, T_w_bj (unweighted).
  Vector6d Residual(const SE3& T_w_bi, const SE3& T_w_bj, const Eigen::Vector3d& bg,
                    double scale) const;

 private:
  void Reset();
  void IntegrateStep(const OdometerSample& a, const OdometerSample& b);

  OdometerNoise noise_;
  SE3 T_b_o_;
  Eigen::Matrix3d R_b_o_;
  Eigen::Matrix3d lever_hat_;  ///< [p_b_o]x
  double reintegrate_gyro_;
  Eigen::Vector3d bg_;
  double scale_;
  std::vector<OdometerSample> samples_;

  double dt_ = 0.0;
  double distance_ = 0.0;
  Eigen::Vector3d alpha_;
  Eigen::Quaterniond dq_;
  Matrix9d cov_;
  Eigen::Matrix3d d_alpha_d_bg_, d_theta_d_bg_;
  Eigen::Vector3d d_alpha_d_scale_;
  Eigen::Matrix3d d_alpha_d_sg_, d_theta_d_sg_;
};

}  // namespace fusemap
