// A trajectory as files hold it: stamped (or unstamped) 4x4 poses, the type evaluation works on.
// Its readers and writers are io/trajectory_io.h.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <vector>

namespace fusemap {

/// A sequence of poses T_w_b (w: the trajectory's own world frame, b: the tracked body).
struct Trajectory {
  std::string source;                  ///< file it was read from (names it in error messages)
  std::vector<int64_t> t_ns;           ///< non-decreasing stamps; empty when unstamped
  std::vector<Eigen::Matrix4d> T_w_b;  ///< one homogeneous pose per entry

  size_t size() const { return T_w_b.size(); }
  bool empty() const { return T_w_b.empty(); }
  /// True when every pose has a stamp (TUM); false for KITTI files.
  bool stamped() const { return !t_ns.empty() && t_ns.size() == T_w_b.size(); }
  Eigen::Vector3d Position(size_t i) const { return T_w_b[i].topRightCorner<3, 1>(); }
};

}  // namespace fusemap
