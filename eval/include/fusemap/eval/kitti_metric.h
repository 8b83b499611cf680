// KITTI's odometry metric (the devkit's evaluate_odometry): the relative error over every
// subsequence of 100, 200, ..., 800 m of ground-truth path, starting every 10th frame.
#pragma once

#include <array>
#include <cstddef>
#include <vector>

#include "fusemap/core/trajectory.h"

namespace fusemap::eval {

/// The segment lengths of the KITTI benchmark [m].
inline constexpr std::array<double, 8> kKittiSegmentLengths = {100, 200, 300, 400,
                                                               500, 600, 700, 800};
/// A new segment starts every 10th frame ("every second" at KITTI's 10 Hz).
inline constexpr size_t kKittiStepFrames = 10;

struct KittiSegmentError {
  size_t first_frame = 0;
  size_t last_frame = 0;
  double length_m = 0.0;
  double t_err = 0.0;  ///< translation error / length [m/m]
  double r_err = 0.0;  ///< rotation error / length [rad/m]
};

struct KittiLengthError {
  double length_m = 0.0;
  size_t count = 0;
  double t_err_percent = 0.0;
  double r_err_deg_per_100m = 0.0;
};

struct KittiMetric {
  std::vector<KittiSegmentError> segments;   ///< empty when the path is shorter than 100 m
  double t_err_percent = 0.0;                ///< mean t_err * 100
  double r_err_deg_per_100m = 0.0;           ///< mean r_err in deg per 100 m
  std::vector<KittiLengthError> per_length;  ///< the same means for each length that occurs
  bool available() const { return !segments.empty(); }
};

/// ref (ground truth) and est are associated: pose i with pose i. The devkit's rules: path
/// length from the ground truth; a segment ends at the first frame whose distance exceeds
/// start + length; error pose (est_delta)^-1 gt_delta with general 4x4 inverses; rotation error
/// acos(clamp((trace(R) - 1) / 2)). Computed in double where the devkit uses float.
KittiMetric ComputeKittiMetric(const Trajectory& ref, const Trajectory& est);

}  // namespace fusemap::eval
