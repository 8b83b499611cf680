#include "truth_gnss.h"

#include "fusemap/core/conventions.h"
#include "pose_at.h"

namespace fusemap::pipeline {

TruthGnssFixes::TruthGnssFixes(const GnssDegradationConfig& config,
                               const std::vector<StampedPose>& ground_truth,
                               const Eigen::Vector3d& p_b_a)
    : config_(config),
      ground_truth_(ground_truth),
      p_b_a_(p_b_a),
      rng_(static_cast<std::mt19937::result_type>(config.seed)) {}

std::optional<TruthGnssFix> TruthGnssFixes::At(int64_t t_ns) {
  const int64_t period_ns = SecToNs(1.0 / config_.rate_hz);
  SE3 truth;
  if ((any_fix_ && t_ns - last_fix_ns_ < period_ns) || !PoseAt(ground_truth_, t_ns, &truth)) {
    return std::nullopt;
  }
  const Eigen::Vector3d noise(config_.sigma_h_m * normal_(rng_), config_.sigma_h_m * normal_(rng_),
                              config_.sigma_v_m * normal_(rng_));
  const Eigen::Vector3d sig(config_.sigma_h_m, config_.sigma_h_m, config_.sigma_v_m);
  last_fix_ns_ = t_ns;
  any_fix_ = true;
  return TruthGnssFix{truth * p_b_a_ + noise, sig.cwiseAbs2().asDiagonal()};
}

}  // namespace fusemap::pipeline
