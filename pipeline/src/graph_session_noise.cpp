// The session's covariance scales: the lidar and loop ones as used, and the calibration of the
// lidar, loop, IMU and wheel scales from the residuals after the final solve
// (KeyFrameGraph::CalibrateCovarianceScales).
#include <array>
#include <string>
#include <vector>

#include "graph_session.h"

namespace fusemap::pipeline {

void GraphSession::AddLidarStep(int k, const SE3& T_prev_this, const Matrix6d& cov) {
  const Eigen::Matrix<double, 6, 1> f = ctx_.config->noise.LidarJitterShares();
  if (f.isZero()) {
    graph_.AddLidarOdometry(k - 1, k, T_prev_this, cov);
    return;
  }
  // Per axis of the lidar frame: the step keeps D_s C D_s, each key frame's error D_j C D_j / 2
  // (one share for all axes: (1 - f) C and f C / 2).
  const Eigen::Matrix<double, 6, 1> d_step = (1.0 - f.array()).sqrt().matrix();
  const Eigen::Matrix<double, 6, 1> d_own = f.array().sqrt().matrix();
  graph_.AddLidarOdometryWithJitter(k - 1, k, T_prev_this,
                                    d_step.asDiagonal() * cov * d_step.asDiagonal());
  // Each key frame's error gets its prior with the first step that reaches it.
  const Matrix6d cov_jitter = 0.5 * (d_own.asDiagonal() * cov * d_own.asDiagonal());
  if (jitter_priors_upto_ < k - 1) {
    graph_.AddLidarJitterPrior(k - 1, cov_jitter);
    ++jitter_priors_;
  }
  graph_.AddLidarJitterPrior(k, cov_jitter);
  ++jitter_priors_;
  jitter_priors_upto_ = k;
}

double GraphSession::LidarCovarianceScale(FactorType type) const {
  return ctx_.config->noise.lidar_covariance_scale * graph_.CovarianceScale(type);
}

void GraphSession::CalibrateCovariances() {
  // A scale estimated from a handful of factors is mostly their noise: a type with fewer than
  // calibration_min_factors keeps its configured covariance.
  const int min_factors = ctx_.config->noise.calibration_min_factors;
  std::vector<FactorType> types;
  const auto offer = [&](bool used, int count, FactorType type) {
    if (!used || count == 0) return;
    if (count >= min_factors) {
      types.push_back(type);
      return;
    }
    notes_.push_back(
        std::string(FactorTypeName(type)) + " covariance not calibrated: " + std::to_string(count) +
        " factors, below noise.calibration_min_factors (" + std::to_string(min_factors) + ")");
  };
  offer(use_.lidar, graph_.NumKeyFrames() - 1, FactorType::kLidar);
  offer(use_.lidar, jitter_priors_, FactorType::kLidarJitter);
  offer(use_.loop, loops_, FactorType::kLoop);
  // An external odometry's stated noise (odometry_prior sigmas) is a guess like the lidar's.
  offer(use_.odometry, odometry_factors_, FactorType::kOdometry);
  if (ctx_.config->noise.calibrate_imu_wheel) {
    offer(use_.imu, imu_factors_, FactorType::kImu);
    // A wheel noise the log states in full (a bag's twist covariance) is kept: one scale would
    // override it. A simulated drive states the forward term only; the vehicle constraint's
    // lateral and vertical terms are what the scale estimates there.
    const std::array<bool, 3>& each = graph_.config().wheel_noise_stated;
    const bool stated = each[0] && each[1] && each[2];
    if (stated && use_.wheel) {
      notes_.push_back("wheel covariance not calibrated: the log states its noise in full");
    } else {
      offer(use_.wheel, wheel_factors_, FactorType::kWheel);
    }
  }
  if (types.empty()) return;
  calibration_ = graph_.CalibrateCovarianceScales(types, ctx_.config->noise.calibration_rounds);
  for (size_t i = solves_.size(); i < graph_.reports().size(); ++i) {
    solves_.push_back(graph_.reports()[i]);
  }
  PullEstimates(0);
}

}  // namespace fusemap::pipeline
