// The run's reference checked against its own velocities before it scores anything, and the
// velocity-consistent reference made from it (eval/reference_check.h).
#pragma once

#include <string>
#include <vector>

#include "fusemap/eval/reference_check.h"
#include "fusemap/io/sensor_log.h"

namespace fusemap::pipeline {

struct ReferenceOutcome {
  bool checked = false;
  double window_s = 0.0;  ///< 10 s, or half the reference's span when it is shorter than 20 s
  eval::ReferenceCheck check;
  std::vector<StampedPose> smoothed;  ///< ground truth with the smoothed positions
};

/// Checks the log's ground truth when it reports velocities (SensorLog::ground_truth_motion);
/// adds a note when it cannot, and a warning when the positions disagree with the velocities
/// beyond the stated accuracy.
ReferenceOutcome CheckLogReference(const SensorLog& log, std::vector<std::string>* notes);

}  // namespace fusemap::pipeline
