// Pairing the poses of a reference and an estimate, as evo's `associate_trajectories` does.
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

#include "fusemap/core/trajectory.h"

namespace fusemap::eval {

/// Index pairs: ref.T_w_b[ref_index[k]] belongs with est.T_w_b[est_index[k]].
struct Association {
  std::vector<size_t> ref_index;
  std::vector<size_t> est_index;
  size_t size() const { return ref_index.size(); }
};

/// evo's rule: the shorter trajectory (the estimate when both are equally long) is walked in
/// order, and each of its stamps takes the closest stamp of the other one (the first on a tie)
/// when |t_est + offset - t_ref| <= max_diff. A pose of the longer trajectory may be taken twice.
/// The comparison is evo's to the last bit: stamps as the float64 seconds a parser makes of
/// their decimal text, the offset added to the longer trajectory's stamps (subtracted from the
/// reference's when the estimate is the shorter one). Exact ties, which float64 rounding then
/// breaks one way or the other, do occur on real data (fr2/desk has one). Throws InputError
/// naming both files when nothing is associated, or when a trajectory has no stamps.
Association AssociateByTime(const Trajectory& ref, const Trajectory& est, double max_diff_s = 0.01,
                            double est_offset_s = 0.0);

/// A stamp as the float64 seconds a decimal parser makes of "<s>.<9 digits>".
double StampSeconds(int64_t t_ns);

/// Unstamped (KITTI) trajectories pair pose i with pose i; they must be equally long.
Association AssociateByIndex(const Trajectory& ref, const Trajectory& est);

/// By time when both are stamped, by index when neither is; a mix is an error.
Association Associate(const Trajectory& ref, const Trajectory& est, double max_diff_s = 0.01,
                      double est_offset_s = 0.0);

/// The poses (and stamps) at the given indices, in that order.
Trajectory Subset(const Trajectory& traj, const std::vector<size_t>& index);

}  // namespace fusemap::eval
