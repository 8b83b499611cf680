#include "fusemap/eval/evaluate.h"

#include "fusemap/core/error.h"

namespace fusemap::eval {

EvalResult Evaluate(const Trajectory& ref, const Trajectory& est, const EvalOptions& options) {
  if (ref.empty()) throw InputError(ref.source, 0, "the reference has no poses");
  if (est.empty()) throw InputError(est.source, 0, "the estimate has no poses");
  EvalResult r;
  r.options = options;
  r.ref_poses = ref.size();
  r.est_poses = est.size();
  r.association = Associate(ref, est, options.max_diff_s, options.est_offset_s);
  r.ref = Subset(ref, r.association.ref_index);
  const Trajectory est_assoc = Subset(est, r.association.est_index);
  try {
    r.alignment = ComputeAlignment(r.ref, est_assoc, options.align);
    r.est_aligned = ApplyAlignment(est_assoc, r.alignment);
    r.ape = ComputeApe(r.ref, r.est_aligned, options.relation);
  } catch (const NumericError& e) {
    // Name the files: the figures of these two trajectories cannot be computed.
    throw InputError(est.source, 0,
                     std::string(e.what()) + " (against the reference '" + ref.source + "')");
  }
  try {
    r.rpe = ComputeRpe(r.ref, r.est_aligned, options.relation, options.rpe);
  } catch (const NumericError& e) {
    throw InputError(
        est.source, 0,
        std::string(e.what()) + " (" + std::to_string(r.association.size()) + " associated poses)");
  }
  if (options.kitti_metric) r.kitti = ComputeKittiMetric(r.ref, r.est_aligned);
  return r;
}

}  // namespace fusemap::eval
