// LidarOdometry::Register: one scan against the local map, from the prediction and, when that
// is not accepted, from the retries (rotation first, wider gates, other starts).
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <utility>
#include <vector>

#include "fusemap/core/conventions.h"
#include "fusemap/core/so3.h"
#include "fusemap/frontend/odometry.h"

namespace fusemap::frontend {

namespace {
// 99.9 % quantile of the chi-square distribution with 6 degrees of freedom.
constexpr double kChi2Dof6P999 = 22.458;

// Why a registration started at T_start is not accepted (kNone: accepted). from_prior: T_start
// is the prior's prediction, and a result the prior's own noise cannot explain is not taken
// either (see OdometryOptions::prior_sigma_translation).
ScanWarning Check(const RegistrationResult& r, const SE3& T_start, const OdometryOptions& o,
                  bool from_prior = false) {
  if (!r.usable) return ScanWarning::kRegistrationFailed;
  const SE3 dev = T_start.Inverse() * r.T_target_source;
  const double dev_rot = so3::LogQ(dev.q).norm();
  if (dev.p.norm() > o.max_jump_translation || dev_rot > o.max_jump_rotation_deg * M_PI / 180.0) {
    return ScanWarning::kImplausibleJump;
  }
  if (from_prior && o.prior_sigma_translation > 0.0 && o.prior_sigma_rotation_deg > 0.0) {
    const double st = o.prior_sigma_translation;
    const double sr = o.prior_sigma_rotation_deg * M_PI / 180.0;
    const double d2 = dev.p.squaredNorm() / (st * st) + dev_rot * dev_rot / (sr * sr);
    if (d2 > kChi2Dof6P999) return ScanWarning::kImplausibleJump;
  }
  return ScanWarning::kNone;
}
}  // namespace

RegistrationResult LidarOdometry::RotationFirstSolve(const std::vector<Eigen::Vector3d>& source,
                                                     const RegistrationOptions& ro,
                                                     const SE3& T_pred) const {
  RegistrationOptions rot = ro;
  rot.rotation_only = true;
  const RegistrationResult r0 = RegisterPointToPlane(source, map_, T_pred, rot);
  if (!r0.T_target_source.p.allFinite() || !r0.T_target_source.q.coeffs().allFinite()) {
    return RegistrationResult{};
  }
  RegistrationOptions local = ro;
  local.kernel_scale_start = options_.rotation_first_kernel;
  return RegisterPointToPlane(source, map_, r0.T_target_source, local, &T_pred);
}

bool LidarOdometry::RotationFirst(const std::vector<Eigen::Vector3d>& source,
                                  const RegistrationOptions& ro, OdometryStep* step) {
  const RegistrationResult& first = step->registration;
  const double dev_first = (step->T_pred.Inverse() * first.T_target_source).p.norm();
  if (dev_first <= options_.rotation_first_distance) return false;
  RegistrationResult r1 = RotationFirstSolve(source, ro, step->T_pred);
  if (Check(r1, step->T_pred, options_) != ScanWarning::kNone) return false;
  // Near-ties keep the result nearer the prediction; the farther one must have clearly more.
  const double dev_r1 = (step->T_pred.Inverse() * r1.T_target_source).p.norm();
  const int margin = (dev_r1 < dev_first ? -1 : 1) * first.num_inliers / 20;
  if (r1.num_inliers <= first.num_inliers + margin) return false;
  step->registration = std::move(r1);
  step->rotation_first = true;
  ++warnings_.rotation_first;
  return true;
}

ScanWarning LidarOdometry::Register(const std::vector<Eigen::Vector3d>& source, bool from_prior,
                                    OdometryStep* step) {
  RegistrationOptions ro = options_.registration;
  const double gate = Threshold();
  ro.max_correspondence_distance = gate;
  ro.degeneracy_threshold = options_.degeneracy_threshold;
  step->threshold = gate;
  // Every hypothesis keeps the prediction in the directions the geometry leaves open.
  step->registration = RegisterPointToPlane(source, map_, step->T_pred, ro, &step->T_pred);
  const ScanWarning first = Check(step->registration, step->T_pred, options_, from_prior);
  // A prior's prediction is not the motion model's: its rotation is not the part that is off.
  // Nor is it for a sensor that moves far between scans: there the translation is off.
  const bool rotation_first = !from_prior && options_.rotation_first_distance > 0.0 &&
                              !recent_steps_.empty() &&
                              *std::max_element(recent_steps_.begin(), recent_steps_.end()) <
                                  options_.rotation_first_max_step;
  if (rotation_first && first == ScanWarning::kNone) RotationFirst(source, ro, step);
  if (!options_.retry) return first;
  // A result that holds is taken as it is unless it overlaps poorly and moved far (a third of
  // the jump gates) from the prediction: then it competes with the other hypotheses (a
  // prediction far off can settle in a wrong minimum).
  if (first == ScanWarning::kNone) {
    const SE3 dev = step->T_pred.Inverse() * step->registration.T_target_source;
    const bool far = 3.0 * dev.p.norm() > options_.max_jump_translation ||
                     3.0 * so3::LogQ(dev.q).norm() > options_.max_jump_rotation_deg * M_PI / 180.0;
    if (!far || step->registration.overlap >= options_.retry_below_overlap) return first;
  }
  return Retry(source, ro, from_prior, first, rotation_first, step);
}

bool LidarOdometry::Refine(const std::vector<Eigen::Vector3d>& source, bool from_prior,
                           OdometryStep* step) {
  RegistrationOptions ro = options_.registration;
  ro.max_correspondence_distance = step->threshold;
  ro.degeneracy_threshold = options_.degeneracy_threshold;
  // A refinement in the basin of the converged pose: the re-deskew moves points by centimetres.
  ro.kernel_scale_start = std::min(step->threshold / 3.0, 2.0 * ro.kernel_scale_min);
  const SE3 start = step->registration.T_target_source;
  RegistrationResult r = RegisterPointToPlane(source, map_, start, ro, &step->T_pred);
  if (Check(r, from_prior ? step->T_pred : start, options_, from_prior) != ScanWarning::kNone) {
    return false;
  }
  step->registration = std::move(r);
  return true;
}

std::vector<SE3> LidarOdometry::RetryStarts(bool from_prior, const SE3& T_pred) const {
  // Key-frame logs (scans chosen by motion, irregular in time) move by about the same step per
  // scan rather than at a constant velocity: the last step repeated is a hypothesis too.
  // A prior's prediction is the only start: the last pose and the last step are what the prior
  // already corrected (a result near them but far from the prior is a wrong minimum).
  std::vector<SE3> starts{T_pred};
  if (!from_prior) {
    starts.push_back(T_last_ * last_step_);
    starts.push_back(T_last_);
  }
  for (size_t i = starts.size(); i-- > 1;) {
    for (size_t j = 0; j < i; ++j) {
      const SE3 d = starts[j].Inverse() * starts[i];
      if (d.p.norm() < 0.02 && so3::LogQ(d.q).norm() < 0.01) {
        starts.erase(starts.begin() + static_cast<std::ptrdiff_t>(i));
        break;
      }
    }
  }
  return starts;
}

ScanWarning LidarOdometry::Retry(const std::vector<Eigen::Vector3d>& source,
                                 const RegistrationOptions& ro, bool from_prior, ScanWarning first,
                                 bool rotation_first, OdometryStep* step) {
  // Coarse to fine from each hypothesis: the prediction and (when it moved) the last pose, each
  // turned about the sensor's z axis; a wide gate first, then the normal one.
  const std::vector<SE3> starts = RetryStarts(from_prior, step->T_pred);
  const SE3* anchor = &step->T_pred;
  // First the hypotheses as they are at the normal gate (twice the iterations), then, when
  // none holds, each turned about the sensor's z axis with a wide gate and refined.
  RegistrationOptions patient = ro;
  patient.max_iterations = 2 * ro.max_iterations;
  RegistrationOptions wide = patient;
  wide.max_correspondence_distance =
      std::max(options_.initial_threshold, 2.0 * ro.max_correspondence_distance);
  RegistrationResult best;
  bool from_first = false;
  // Later hypotheses must beat the earlier ones clearly: near-ties keep the nearer prediction.
  auto consider = [&](const RegistrationResult& r, const SE3& T0) {
    if (Check(r, from_prior ? step->T_pred : T0, options_, from_prior) != ScanWarning::kNone) {
      return;
    }
    if (!best.usable || r.num_inliers > best.num_inliers + best.num_inliers / 20) {
      best = r;
      from_first = false;
    }
  };
  if (first == ScanWarning::kNone) {
    best = step->registration;
    from_first = true;
  }
  if (rotation_first && first != ScanWarning::kNone) {
    consider(RotationFirstSolve(source, ro, step->T_pred), step->T_pred);
  }
  for (size_t i = 0; i < starts.size(); ++i) {
    if (i == 0 && step->registration.iterations < ro.max_iterations) continue;  // settled already
    consider(RegisterPointToPlane(source, map_, starts[i], patient, anchor), starts[i]);
  }
  const double step_rad = options_.retry_yaw_step_deg * M_PI / 180.0;
  const int turns = static_cast<int>(options_.retry_yaw_max_deg / options_.retry_yaw_step_deg);
  for (int k = 0; k <= turns && !(best.usable && best.overlap >= options_.retry_below_overlap);
       ++k) {
    for (int sign : {1, -1}) {
      if (k == 0 && sign < 0) continue;
      const double yaw = sign * k * step_rad;
      for (const SE3& start : starts) {
        const SE3 T0 =
            start * SE3(so3::ExpQ(Eigen::Vector3d(0.0, 0.0, yaw)), Eigen::Vector3d::Zero());
        const RegistrationResult coarse = RegisterPointToPlane(source, map_, T0, wide, anchor);
        if (!coarse.usable) continue;
        const RegistrationResult fine =
            RegisterPointToPlane(source, map_, coarse.T_target_source, patient, anchor);
        consider(fine.usable ? fine : coarse, T0);
      }
    }
  }
  if (from_first) return ScanWarning::kNone;
  if (!best.usable || best.overlap < options_.retry_min_overlap) return first;
  step->registration = best;
  step->retried = true;
  return ScanWarning::kNone;
}

}  // namespace fusemap::frontend
