#include "pose_at.h"

#include <algorithm>

namespace fusemap::pipeline {

bool PoseAt(const std::vector<StampedPose>& poses, int64_t t_ns, SE3* out) {
  if (poses.empty() || t_ns < poses.front().t_ns || t_ns > poses.back().t_ns) return false;
  auto it = std::lower_bound(poses.begin(), poses.end(), t_ns,
                             [](const StampedPose& s, int64_t t) { return s.t_ns < t; });
  if (it == poses.begin() || it->t_ns == t_ns) {
    *out = SE3(it->q, it->p);
    return true;
  }
  const StampedPose& b = *it;
  const StampedPose& a = *(it - 1);
  const double u = static_cast<double>(t_ns - a.t_ns) / static_cast<double>(b.t_ns - a.t_ns);
  *out = SE3(a.q.slerp(u, b.q), (1.0 - u) * a.p + u * b.p);
  return true;
}

}  // namespace fusemap::pipeline
