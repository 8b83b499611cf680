// IMU noise as datasheet continuous-time densities.
#pragma once

#include <Eigen/Core>
#include <string>

namespace fusemap {

/// The largest scale-factor sigma the noise models accept (10 %).
inline constexpr double kMaxScaleSigma = 0.1;

/// Throws ConfigError naming `field` unless `sigma` is a finite scale-factor sigma in
/// [0, kMaxScaleSigma] (ImuNoise and OdometerNoise check theirs with it).
void CheckScaleSigma(double sigma, const std::string& field);

struct ImuNoise {
  double acc_white = 2.0e-3;     ///< sigma_a  [m/s^2/sqrt(Hz)] accelerometer white noise
  double gyro_white = 1.7e-4;    ///< sigma_g  [rad/s/sqrt(Hz)] gyro white noise
  double acc_bias_rw = 3.0e-3;   ///< sigma_ba [m/s^3/sqrt(Hz)] accelerometer bias random walk
  double gyro_bias_rw = 2.0e-5;  ///< sigma_bg [rad/s^2/sqrt(Hz)] gyro bias random walk
  /// Per-axis white-noise densities (x, y, z of the IMU frame, same units as above); all zero:
  /// acc_white / gyro_white on every axis. Three equal values give exactly the scalar result.
  Eigen::Vector3d acc_white_xyz = Eigen::Vector3d::Zero();
  Eigen::Vector3d gyro_white_xyz = Eigen::Vector3d::Zero();
  /// Per-axis scale-factor uncertainty (1 sigma, dimensionless; a datasheet figure, the same on
  /// each axis): the true reading is (m - b) / (1 + s), s constant over the run. 0 leaves it out
  /// of the pre-integration covariance (docs/math.md, "Scale-factor uncertainty").
  double acc_scale_sigma = 0.0;
  double gyro_scale_sigma = 0.0;

  /// The density of each axis: the *_xyz value when set, else the scalar.
  Eigen::Vector3d AccWhite() const { return PerAxis(acc_white_xyz, acc_white); }
  Eigen::Vector3d GyroWhite() const { return PerAxis(gyro_white_xyz, gyro_white); }

  /// Throws ConfigError naming the field when a density is not finite and positive (a *_xyz
  /// triple may also be all zero) or a scale sigma is not finite and in [0, 0.1].
  void Validate(const std::string& prefix = "imu.noise") const;
  /// Every density and scale sigma multiplied by s (the noise scale `imu-check` suggests): the
  /// covariance times s^2.
  ImuNoise Scaled(double s) const {
    return {acc_white * s,     gyro_white * s,     acc_bias_rw * s,     gyro_bias_rw * s,
            acc_white_xyz * s, gyro_white_xyz * s, acc_scale_sigma * s, gyro_scale_sigma * s};
  }
  /// Whether either scale sigma is set (> 0).
  bool HasScaleTerm() const { return acc_scale_sigma > 0.0 || gyro_scale_sigma > 0.0; }

 private:
  static Eigen::Vector3d PerAxis(const Eigen::Vector3d& xyz, double scalar) {
    return xyz.isZero(0.0) ? Eigen::Vector3d::Constant(scalar) : xyz;
  }
};

}  // namespace fusemap
