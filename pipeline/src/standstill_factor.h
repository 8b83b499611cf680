// At rest the vehicle does not turn: between two key frames whose every encoder speed is zero,
//   r = 2 vec(q_i^-1 q_j) / sigma   (the rotation between them, sign of w >= 0)
// on the blocks of a wheel factor (pose_i 7, speed_bias_i 9, pose_j 7; speed_bias_i unused).
// With the IMU factor over the same interval, it makes the gyro bias observable while standing
// (the integrated gyro must then give no rotation).
#pragma once

#include <ceres/autodiff_cost_function.h>

#include <memory>

namespace fusemap::pipeline {

/// Rotation sigma of two key frames at rest [rad]: 1 mrad, far below any turn of a vehicle and
/// above the sway of a parked one.
inline constexpr double kStandstillRotationSigma = 1e-3;
/// Encoder speeds at or below this count as standing [m/s] (encoders read zeros at rest).
inline constexpr double kRestSpeedMps = 5e-3;

struct StandstillResidual {
  template <typename T>
  bool operator()(const T* pose_i, const T* /*speed_bias_i*/, const T* pose_j, T* r) const {
    // Quaternions stored x y z w after the position.
    const T* a = pose_i + 3;
    const T* b = pose_j + 3;
    // q = a^-1 b (a conjugated).
    const T w = a[3] * b[3] + a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
    const T x = a[3] * b[0] - a[0] * b[3] - a[1] * b[2] + a[2] * b[1];
    const T y = a[3] * b[1] + a[0] * b[2] - a[1] * b[3] - a[2] * b[0];
    const T z = a[3] * b[2] - a[0] * b[1] + a[1] * b[0] - a[2] * b[3];
    const T s = w < T(0) ? T(-2.0 / kStandstillRotationSigma) : T(2.0 / kStandstillRotationSigma);
    r[0] = s * x;
    r[1] = s * y;
    r[2] = s * z;
    return true;
  }
};

inline std::unique_ptr<ceres::CostFunction> MakeStandstillFactor() {
  return std::make_unique<ceres::AutoDiffCostFunction<StandstillResidual, 3, 7, 9, 7>>(
      new StandstillResidual());
}

}  // namespace fusemap::pipeline
