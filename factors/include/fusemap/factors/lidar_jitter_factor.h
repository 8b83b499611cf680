// Lidar odometry with the front end's own error of each key frame in the state (docs/math.md,
// "Lidar odometry with its jitter in the state"). A scan-to-map front end registers every key
// frame against a local map that moves little from one key frame to the next, so most of its
// error is the registration's error against that map: white from key frame to key frame, not
// summed along the drive. Its steps then have errors e_j - e_i that cancel over longer spans,
// which a white factor per step cannot state. The front end's pose of key frame k is modelled as
// the body pose perturbed on the right by e_k (decoupled, tangent order [dp, dtheta]):
//
//   B_k = T_k (+) e_k = (R_k Exp(e_theta), p_k + R_k e_p)
//   step:    r = L_w Log6(Z^-1 B_i^-1 B_j),   L_w^T L_w = cov_step^-1   (the drift that remains)
//   jitter:  r = L_e e_k,                     L_e^T L_e = cov_jitter^-1
//
// Z is the body-frame step of the front end (RelativePoseMeasurement::FromLidar). Parameter
// blocks: step (pose_i 7, jitter_i 6, pose_j 7, jitter_j 6); jitter prior (jitter 6).
#pragma once

#include <ceres/sized_cost_function.h>

#include "fusemap/core/se3.h"
#include "fusemap/factors/relative_pose_factor.h"

namespace fusemap {

/// T (+) e and its Jacobians with respect to the right tangent perturbation of T and to e.
struct JitteredPose {
  SE3 B;
  Matrix6d d_B_d_T;  ///< d tangent(B) / d tangent(T)
  Matrix6d d_B_d_e;  ///< d tangent(B) / d e
  JitteredPose(const SE3& T, const Vector6d& e);
};

class LidarJitterStepFactor final : public ceres::SizedCostFunction<6, 7, 6, 7, 6> {
 public:
  /// The measurement's covariance is the step's (drift) share. Throws NumericError when it is
  /// not positive definite.
  explicit LidarJitterStepFactor(const RelativePoseMeasurement& step);
  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override;

 private:
  RelativePoseFactor step_;
};

class LidarJitterPriorFactor final : public ceres::SizedCostFunction<6, 6> {
 public:
  /// Throws NumericError when the covariance is not positive definite.
  explicit LidarJitterPriorFactor(const Matrix6d& cov_jitter);
  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override;

 private:
  Matrix6d sqrt_info_;
};

}  // namespace fusemap
