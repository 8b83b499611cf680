// GNSS fixes made from the ground truth (gnss.source: truth, e.g. KITTI raw, whose drives carry
// no receiver of their own): the ground-truth antenna position at a key frame's time plus white
// noise of the configured sigmas, at most gnss.rate_hz, drawn from gnss.seed. The input side of a
// session: GraphSession only adds the fixes it is handed. Each session owns one, so every
// ablation variant sees the same fixes for the same key frames.
#pragma once

#include <Eigen/Core>
#include <optional>
#include <random>
#include <vector>

#include "fusemap/core/types.h"
#include "fusemap/pipeline/config.h"

namespace fusemap::pipeline {

struct TruthGnssFix {
  Eigen::Vector3d p_w;  ///< antenna in the world frame, noise added
  Eigen::Matrix3d cov;  ///< diag(sigma_h^2, sigma_h^2, sigma_v^2)
};

class TruthGnssFixes {
 public:
  /// `ground_truth` (T_w_b) must outlive this.
  TruthGnssFixes(const GnssDegradationConfig& config, const std::vector<StampedPose>& ground_truth,
                 const Eigen::Vector3d& p_b_a);
  /// The fix for a key frame at t_ns: none when the previous one is less than 1 / rate_hz
  /// before it or the ground truth does not cover t_ns.
  std::optional<TruthGnssFix> At(int64_t t_ns);

 private:
  const GnssDegradationConfig& config_;
  const std::vector<StampedPose>& ground_truth_;
  Eigen::Vector3d p_b_a_;
  std::mt19937 rng_;
  std::normal_distribution<double> normal_{0.0, 1.0};
  int64_t last_fix_ns_ = 0;
  bool any_fix_ = false;
};

}  // namespace fusemap::pipeline
