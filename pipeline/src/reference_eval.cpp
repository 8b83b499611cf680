#include "reference_eval.h"

#include <algorithm>
#include <cstdio>

namespace fusemap::pipeline {

ReferenceOutcome CheckLogReference(const SensorLog& log, std::vector<std::string>* notes) {
  ReferenceOutcome out;
  if (log.ground_truth.empty()) return out;
  if (log.ground_truth_motion.size() != log.ground_truth.size()) {
    notes->push_back(
        "reference not checked: it reports no velocities to check its positions against");
    return out;
  }
  std::vector<eval::ReferenceState> states(log.ground_truth.size());
  for (size_t i = 0; i < states.size(); ++i) {
    const ReferenceMotion& m = log.ground_truth_motion[i];
    states[i] = {log.ground_truth[i].t_ns,
                 log.ground_truth[i].p,
                 m.v_w,
                 m.sigma_p_h_m,
                 m.sigma_p_v_m,
                 m.sigma_v_mps};
  }
  const double span_s = 1e-9 * static_cast<double>(states.back().t_ns - states.front().t_ns);
  eval::ReferenceCheckOptions options;
  options.window_s = std::min(options.window_s, 0.5 * span_s);
  options.stride_s = std::min(options.stride_s, 0.5 * options.window_s);
  if (states.size() < 3 || !(options.window_s > 0.0)) {
    notes->push_back("reference not checked: shorter than two of its own samples");
    return out;
  }
  out.checked = true;
  out.window_s = options.window_s;
  out.check = eval::CheckReference(states, options);
  const std::vector<Eigen::Vector3d> p = eval::SmoothReference(states, options);
  out.smoothed = log.ground_truth;
  for (size_t i = 0; i < p.size(); ++i) out.smoothed[i].p = p[i];
  if (!out.check.consistent()) {
    char text[400];
    std::snprintf(text, sizeof(text),
                  "warning: the reference's positions disagree with its own velocities beyond "
                  "its stated accuracy in %zu of %zu windows of %.1f s (worst %.2f m "
                  "horizontally where %.2f m is allowed, %.2f m vertically where %.2f m is): "
                  "errors against it include its own; see the scores against the smoothed "
                  "reference",
                  out.check.windows_beyond, out.check.windows, out.window_s,
                  out.check.worst.horizontal_m, out.check.worst.allowed_h_m,
                  out.check.worst.vertical_m, out.check.worst.allowed_v_m);
    notes->push_back(text);
  }
  return out;
}

}  // namespace fusemap::pipeline
