// Test support: KITTI's OXTS packets as a reference to check (eval/reference_check.h), read
// directly from the packets: positions in local ENU at the first packet, velocities (ve, vn, vu)
// and the unit's own stated accuracies. The pipeline builds the same states from the sensor log
// (io's KITTI raw reader fills SensorLog::ground_truth_motion).
#pragma once

#include <vector>

#include "fusemap/eval/reference_check.h"
#include "fusemap/io/kitti_oxts.h"

namespace fusemap::eval {

/// The OXTS reports its horizontal position and velocity accuracy; it states none for height,
/// which GNSS determines about half as well: sigma_p_v = vertical_factor * pos_accuracy.
inline std::vector<ReferenceState> ReferenceFromOxts(const std::vector<OxtsPacket>& packets,
                                                     double vertical_factor = 2.0) {
  const std::vector<StampedPose> poses = OxtsPosesEnu(packets);
  std::vector<ReferenceState> out(packets.size());
  for (size_t i = 0; i < packets.size(); ++i) {
    const OxtsPacket& p = packets[i];
    ReferenceState& s = out[i];
    s.t_ns = p.t_ns;
    s.p_w = poses[i].p;
    // ENU at the packet is ENU at the first packet to within the meridian convergence, which is
    // below 1e-4 rad over a KITTI drive: far under the velocity's own accuracy.
    s.v_w = Eigen::Vector3d(p.ve, p.vn, p.vu);
    s.sigma_p_h_m = p.pos_accuracy;
    s.sigma_p_v_m = vertical_factor * p.pos_accuracy;
    s.sigma_v_mps = p.vel_accuracy;
  }
  return out;
}

}  // namespace fusemap::eval
