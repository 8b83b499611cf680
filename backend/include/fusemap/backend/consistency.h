// How well the noise model of a solved key-frame graph fits its residuals, per factor type: the
// sum of squared whitened residuals (chi^2) against the residual dimension and against the
// redundancy, the part of that dimension the estimated states do not absorb.
//
// For a linear Gaussian problem with the stated covariances, E[chi^2 of type t] = m_t - a_t with
// m_t the residual dimension and a_t = tr(J_t H^-1 J_t^T) what the parameters absorb (H = J^T J,
// whitened); the redundancies of all types add up to m - n (n estimated parameters). So
// chi2 / redundancy near 1 says the type's covariances are right; chi2 / dof is always below it.
#pragma once

#include <map>
#include <nlohmann/json_fwd.hpp>
#include <string>
#include <utility>
#include <vector>

namespace fusemap {

struct FactorTypeConsistency {
  int factors = 0;
  int dof = 0;               ///< residual dimension (not reduced by the parameters)
  double chi2 = 0.0;         ///< sum of |r|^2, whitened, without the robust loss
  double robust_chi2 = 0.0;  ///< sum of rho(|r|^2), the robust loss applied (= chi2 without one)
  /// dof minus what the parameters absorb, tr(J_t H^-1 J_t^T) with the robust weights of the
  /// solution: exact for types of at most ConsistencyReport::kExactRows rows, else a
  /// Hutchinson estimate with `probes` seeded sign vectors. Negative when not computed.
  double redundancy = -1.0;
  /// The factor type's covariances are the configured ones times this (KeyFrameGraph::
  /// SetCovarianceScale, CalibrateCovarianceScales).
  double covariance_scale = 1.0;
  /// The variance-component figures CalibrateCovarianceScales uses: chi^2 (no robust loss) and
  /// redundancy (no robust weights) of the factors within the type's gate (99.9 % quantile of
  /// chi^2 of their dimension times the type's median chi^2 over chi^2's median), and how many
  /// were outside it. gated_redundancy is negative when not computed.
  double gated_chi2 = 0.0;
  double gated_redundancy = -1.0;
  int outside_gate = 0;
  /// Wheel factors: chi^2 and dimension share per noise source over all of the type's factors
  /// (wheel_noise_split.h; chi2 and share of each name: forward, lateral, vertical, gyro).
  std::map<std::string, std::pair<double, double>> noise_parts;
  double chi2_per_dof() const { return dof > 0 ? chi2 / dof : 0.0; }
  /// gated_chi2 / gated_redundancy; 0 when not positive or not computed.
  double gated_chi2_per_redundancy() const {
    return gated_redundancy > 0.0 ? gated_chi2 / gated_redundancy : 0.0;
  }
  double robust_chi2_per_dof() const { return dof > 0 ? robust_chi2 / dof : 0.0; }
  /// robust_chi2 / redundancy; 0 when the redundancy is not positive or not computed.
  double robust_chi2_per_redundancy() const {
    return redundancy > 0.0 ? robust_chi2 / redundancy : 0.0;
  }
};

struct ConsistencyReport {
  std::map<std::string, FactorTypeConsistency> by_type;  ///< FactorTypeName -> figures
  int parameters = 0;  ///< estimated parameters (tangent dimension of the variable blocks)
  bool redundancy_computed = false;
  static constexpr int kExactRows = 96;  ///< types with at most this many rows: exact
  int probes = 0;                        ///< Hutchinson probes per larger type
};

/// One round of CalibrateCovarianceScales, per calibrated type: chi^2 / redundancy of its
/// factors within the gate at the start of the round, how many were outside it, and the
/// covariance scale after the round. Lidar odometry and loops estimated together (neither with
/// the redundancy to be estimated alone) are listed under kJointLidarLoop in chi2_per_redundancy.
inline constexpr char kJointLidarLoop[] = "lidar+loop";
struct CovarianceCalibrationRound {
  std::map<std::string, double> chi2_per_redundancy;
  std::map<std::string, int> outliers;
  std::map<std::string, double> scales;
};

nlohmann::json ToJson(const FactorTypeConsistency& c);
nlohmann::json ToJson(const ConsistencyReport& report);

/// One line per factor type, e.g. "lidar: 119 factors, dof 714, chi2/dof 0.52, chi2/redundancy
/// 1.01 (robust), covariance scale 1".
std::vector<std::string> FormatConsistency(const ConsistencyReport& report);

}  // namespace fusemap
