// How an odometry's relative-pose error grows with the span it covers, per axis: the figure that
// tells a front end whose error is each pose's own (a scan-to-map registration's error against its
// map, which cancels over longer spans) from one whose error accumulates step by step.
#pragma once

#include <array>
#include <vector>

#include "fusemap/core/trajectory.h"

namespace fusemap::eval {

/// One axis of the span error: its root mean square per span and the fit
/// `ms(n) = own + n * accumulating` of its mean square over the spans (both >= 0).
struct AxisErrorGrowth {
  std::vector<double> rms;    ///< per span, in the span order of ErrorGrowth::spans [m or rad]
  double own = 0.0;           ///< the poses' own part of every span's mean square [m^2 or rad^2]
  double accumulating = 0.0;  ///< added per step [m^2 or rad^2]
  /// own / (own + accumulating): the share of one step's mean square that is the two poses'
  /// own error (noise.lidar_jitter_share's f when the estimate is the lidar odometry's key
  /// frames); 0 when the axis has no error at all.
  double own_share = 0.0;
};

/// The span errors E = (ref_i^-1 ref_j)^-1 (est_i^-1 est_j) for every i and j = i + n, as the
/// 6-vector [translation of E, rotation vector of E] in the reference's frame at pose j (axes
/// dx dy dz rx ry rz), per span n.
struct ErrorGrowth {
  std::vector<int> spans;     ///< the spans used, in poses
  std::vector<size_t> pairs;  ///< span errors per span
  std::array<AxisErrorGrowth, 6> axes;
};

/// The span lengths fitted by default: 1, 2, 3, 5, 8, 12 and 20 poses.
std::vector<int> DefaultErrorGrowthSpans();

/// Span errors of associated trajectories (pose i with pose i). Spans with fewer than
/// `min_pairs` errors are left out; throws NumericError when fewer than 3 spans remain, when the
/// trajectories differ in size, when a span is not positive or increasing, or on a non-finite
/// pose.
ErrorGrowth ComputeErrorGrowth(const Trajectory& ref, const Trajectory& est,
                               const std::vector<int>& spans = DefaultErrorGrowthSpans(),
                               size_t min_pairs = 10);

}  // namespace fusemap::eval
