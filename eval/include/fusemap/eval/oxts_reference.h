// KITTI's OXTS packets as a reference to check (reference_check.h): positions in local ENU at the
// first packet, velocities (ve, vn, vu) and the unit's own stated accuracies.
#pragma once

#include <vector>

#include "fusemap/eval/reference_check.h"
#include "fusemap/io/kitti_oxts.h"

namespace fusemap::eval {

/// The OXTS reports its horizontal position and velocity accuracy; it states none for height,
/// which GNSS determines about half as well: sigma_p_v = vertical_factor * pos_accuracy.
std::vector<ReferenceState> ReferenceFromOxts(const std::vector<OxtsPacket>& packets,
                                              double vertical_factor = 2.0);

}  // namespace fusemap::eval
