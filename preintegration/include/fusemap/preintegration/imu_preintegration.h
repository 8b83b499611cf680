// IMU pre-integration between two key frames (docs/math.md, "IMU pre-integration"): mid-point
// integration of (alpha, dR, beta), the 15x15 covariance of [dalpha, dtheta, dbeta, dba, dbg] with
// bias random walk (and, when set, the per-axis scale-factor uncertainty), the bias Jacobians,
// first-order bias correction and re-integration from the raw samples when the bias moves past a
// threshold.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <vector>

#include "fusemap/core/conventions.h"
#include "fusemap/core/sample_span.h"
#include "fusemap/core/types.h"
#include "fusemap/preintegration/imu_noise.h"

namespace fusemap {

using Matrix15d = Eigen::Matrix<double, 15, 15>;
using Vector15d = Eigen::Matrix<double, 15, 1>;

/// Bias magnitude changes past which the first-order correction is replaced by re-integration.
struct ReintegrationThreshold {
  double acc = 0.05;    ///< |b_a - b̄_a| [m/s^2]
  double gyro = 0.005;  ///< |b_g - b̄_g| [rad/s]
};

class ImuPreintegration {
 public:
  /// An empty interval at the linearisation biases (ba, bg). Noise is validated.
  ImuPreintegration(const ImuNoise& noise, const Eigen::Vector3d& ba, const Eigen::Vector3d& bg,
                    ReintegrationThreshold threshold = {});

  /// Pre-integrates `samples` (already sliced to the interval: see SliceImu). At least two
  /// samples, strictly increasing, all finite; throws Error otherwise.
  static ImuPreintegration FromSamples(const std::vector<ImuSample>& samples, const ImuNoise& noise,
                                       const Eigen::Vector3d& ba, const Eigen::Vector3d& bg,
                                       ReintegrationThreshold threshold = {});

  /// The same, taking the samples over (moved in, not copied) to keep for re-integration.
  static ImuPreintegration FromSamples(std::vector<ImuSample>&& samples, const ImuNoise& noise,
                                       const Eigen::Vector3d& ba, const Eigen::Vector3d& bg,
                                       ReintegrationThreshold threshold = {});

  /// Pre-integrates `stream` (e.g. a view of the log's IMU, see ImuCovering) over [t_i_ns,
  /// t_j_ns]: SliceImu's samples, the two ends interpolated, made once as this object's own.
  /// Throws SliceImu's errors when the stream does not cover the interval.
  static ImuPreintegration Between(SampleSpan<ImuSample> stream, int64_t t_i_ns, int64_t t_j_ns,
                                   const ImuNoise& noise, const Eigen::Vector3d& ba,
                                   const Eigen::Vector3d& bg,
                                   ReintegrationThreshold threshold = {});

  /// Appends one sample; from the second one on, integrates the step from the previous one.
  void Add(const ImuSample& sample);

  /// Re-integrates all stored samples at new linearisation biases.
  void Reintegrate(const Eigen::Vector3d& ba, const Eigen::Vector3d& bg);
  /// Re-integrates when (ba, bg) is past the threshold from the linearisation biases.
  /// Returns true when it did.
  bool ReintegrateIfNeeded(const Eigen::Vector3d& ba, const Eigen::Vector3d& bg);

  // ---- the pre-integrated measurement at the linearisation biases -------------------------
  double dt() const { return dt_; }  ///< t_j - t_i [s]
  int64_t t_start_ns() const { return samples_.empty() ? 0 : samples_.front().t_ns; }
  int64_t t_end_ns() const { return samples_.empty() ? 0 : samples_.back().t_ns; }
  const Eigen::Vector3d& alpha() const { return alpha_; }
  const Eigen::Quaterniond& delta_q() const { return dq_; }
  const Eigen::Vector3d& beta() const { return beta_; }
  const Eigen::Vector3d& lin_ba() const { return ba_; }
  const Eigen::Vector3d& lin_bg() const { return bg_; }
  /// The 15x15 covariance of [dalpha, dtheta, dbeta, dba, dbg], assembled from its blocks.
  Matrix15d covariance() const;
  const std::vector<ImuSample>& samples() const { return samples_; }
  const ImuNoise& noise() const { return noise_; }

  // Bias Jacobians (the non-zero bias columns of J = prod F): d alpha / d ba, ...
  const Eigen::Matrix3d& d_alpha_d_ba() const { return d_alpha_d_ba_; }
  const Eigen::Matrix3d& d_alpha_d_bg() const { return d_alpha_d_bg_; }
  /// d theta / d bg (theta the right perturbation of dR, as the residual uses it).
  Eigen::Matrix3d d_theta_d_bg() const { return dR_.transpose() * d_phi_d_bg_; }
  const Eigen::Matrix3d& d_beta_d_ba() const { return d_beta_d_ba_; }
  const Eigen::Matrix3d& d_beta_d_bg() const { return d_beta_d_bg_; }
  /// The full 15x15 J (identity plus the bias columns above), for tests and reports.
  Matrix15d Jacobian() const;
  /// d [alpha, theta, beta] / d [s_a, s_g]: the deltas' Jacobian with respect to per-axis scale
  /// errors (true reading (m - b) - s (.) (m - b) to first order). Tracked only while a scale
  /// sigma is set (ImuNoise::HasScaleTerm); zero otherwise.
  Eigen::Matrix<double, 9, 6> ScaleJacobian() const;

  // ---- first-order bias correction ----------------------------------------------------------
  Eigen::Vector3d CorrectedAlpha(const Eigen::Vector3d& ba, const Eigen::Vector3d& bg) const;
  Eigen::Vector3d CorrectedBeta(const Eigen::Vector3d& ba, const Eigen::Vector3d& bg) const;
  Eigen::Quaterniond CorrectedDeltaQ(const Eigen::Vector3d& bg) const;

  /// The state at t_j predicted from the state at t_i (biases of i, first-order corrected).
  NavState Predict(const NavState& state_i) const;

  /// The 15-dim residual [r_p, r_theta, r_v, r_ba, r_bg] of math.md (unweighted).
  Vector15d Residual(const NavState& state_i, const NavState& state_j) const;

 private:
  void Reset();
  void IntegrateStep(const ImuSample& a, const ImuSample& b);
  /// The scale Jacobians' step, J_s <- F J_s + B_s diag(reading - bias), before the deltas move.
  struct ScaleStep {
    double dt;
    Eigen::Vector3d m, w, f_k, f_k1;  // F(beta, phi) = [m]x, mid rate, both specific forces
    Eigen::Matrix3d R_k, R_k1, dtH, F_b_bg;
  };
  void StepScaleJacobians(const ScaleStep& st);
  /// Throws unless `sample` is finite and (when there is one) after `prev`.
  static void CheckNext(const ImuSample* prev, const ImuSample& sample);

  ImuNoise noise_;
  ReintegrationThreshold threshold_;
  Eigen::Vector3d ba_, bg_;
  std::vector<ImuSample> samples_;

  // The covariance is propagated in transformed coordinates that make F sparse:
  //  - phi = dR * dtheta (the rotation error in the start frame): F(phi, phi) = I and
  //    F(beta, phi) = -dt [a]x, so most 3x3 products become cross products;
  //  - gamma = dalpha - h_k dbeta, h_k the half step just taken: since F(alpha, x) =
  //    h F(beta, x) and the alpha noise is h times the beta noise, gamma' = gamma +
  //    (h_{k-1} + h_k) dbeta carries no noise and no coupling to phi or the biases.
  // covariance() and d_theta_d_bg() transform back. Blocks by 3x3, upper triangle only; blocks
  // that stay zero (phi-ba, ba-bg) and the bias blocks, which stay multiples of I, are not
  // stored as matrices.
  struct CovBlocks {
    Eigen::Matrix3d gg, gp, gb, g_ba, g_bg, pp, pb, p_bg, bb, b_ba, b_bg;
    double ba_ba = 0.0, bg_bg = 0.0;
  };

  double dt_ = 0.0;
  double h_last_ = 0.0;  // half of the last step [s]
  Eigen::Vector3d alpha_, beta_;
  Eigen::Quaterniond dq_;
  Eigen::Matrix3d dR_;  // dq_ as a matrix
  CovBlocks P_;
  Eigen::Matrix3d d_alpha_d_ba_, d_alpha_d_bg_, d_phi_d_bg_, d_beta_d_ba_, d_beta_d_bg_;
  // Scale Jacobians (phi coordinates as the bias ones; phi does not depend on s_a).
  Eigen::Matrix3d d_alpha_d_sa_, d_beta_d_sa_, d_alpha_d_sg_, d_phi_d_sg_, d_beta_d_sg_;
};

}  // namespace fusemap
