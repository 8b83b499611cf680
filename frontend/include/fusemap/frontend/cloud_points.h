// The key frame's cloud records (fusemap/core/cloud_point.h) under the front end's names, and the
// position of a point of either of the front end's formats.
#pragma once

#include <Eigen/Core>

#include "fusemap/core/cloud_point.h"

namespace fusemap::frontend {

using ::fusemap::CloudPoint;
using ::fusemap::CloudPoints;
using ::fusemap::SharedCloud;

/// The position of a point of either format, in double precision.
inline const Eigen::Vector3d& PositionOf(const Eigen::Vector3d& p) { return p; }
inline Eigen::Vector3d PositionOf(const CloudPoint& p) { return p.xyz(); }

}  // namespace fusemap::frontend
