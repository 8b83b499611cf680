// The check shared by the point-cloud targets.
#pragma once

#include "fusemap/core/types.h"
#include "fuzz_support.h"

namespace fusemap::fuzz {

/// `keeps_non_finite`: the format keeps non-finite points (PCD's organized clouds), whose
/// coordinates may then be NaN/Inf; every other value of every point must be finite.
inline void RequireFiniteScan(const LidarScan& scan, bool keeps_non_finite) {
  for (const LidarPoint& p : scan.points) {
    const bool xyz = std::isfinite(p.x) && std::isfinite(p.y) && std::isfinite(p.z);
    if (!keeps_non_finite) Require(xyz, "accepted point with a non-finite coordinate");
    if (!xyz) continue;
    RequireFinite(p.intensity, "intensity");
    RequireFinite(p.dt_s, "point time");
  }
}

}  // namespace fusemap::fuzz
