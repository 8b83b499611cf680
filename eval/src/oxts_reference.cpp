#include "fusemap/eval/oxts_reference.h"

namespace fusemap::eval {

std::vector<ReferenceState> ReferenceFromOxts(const std::vector<OxtsPacket>& packets,
                                              double vertical_factor) {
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
