// Looking up a pose of a stamped trajectory at any time within its span.
#pragma once

#include <cstdint>
#include <vector>

#include "fusemap/core/se3.h"
#include "fusemap/core/types.h"

namespace fusemap::pipeline {

/// The pose of `poses` (sorted by time) at t (linear / slerp between the samples); false outside
/// the span.
bool PoseAt(const std::vector<StampedPose>& poses, int64_t t_ns, SE3* out);

}  // namespace fusemap::pipeline
