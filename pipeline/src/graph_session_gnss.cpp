// The session's GNSS factors: the fixes of the log (with their slow error in the state, or
// independent with the coth scaling) or from the ground truth, and the per-run estimate of the
// fixes' noise split from their residuals (gnss.calibrate_noise).
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "fusemap/backend/calibration_rounds.h"
#include "fusemap/core/conventions.h"
#include "fusemap/factors/gnss_factor.h"
#include "fusemap/factors/sqrt_information.h"
#include "graph_session.h"

namespace fusemap::pipeline {
namespace {

constexpr double kSettled = 0.05;      // a round that moves no figure by more than this ends
constexpr double kMinSpanInTau = 5.0;  // a run shorter than this many configured taus keeps them

}  // namespace

nlohmann::json ToJson(const GnssNoiseCalibration& c) {
  nlohmann::json rounds = nlohmann::json::array();
  for (const GnssNoiseEstimate& e : c.rounds) rounds.push_back(fusemap::ToJson(e));
  return {{"attempted", c.attempted},
          {"applied", c.applied},
          {"configured",
           {{"correlation_time_s", c.configured_tau_s},
            {"correlated_fraction", c.configured_fraction}}},
          {"rounds", rounds},
          {"used",
           {{"white_scale", c.white_scale_used},
            {"correlated_scale", c.correlated_scale_used},
            {"correlation_time_s", c.tau_s_used}}}};
}

void GraphSession::AddGnss(int k, const KeyFrameInput& kf) {
  const PipelineConfig& c = *ctx_.config;
  const int64_t period_ns = SecToNs(1.0 / c.gnss.rate_hz);
  const Eigen::Vector3d& p_b_a = ctx_.log->extrinsics.p_b_a;
  if (ctx_.gnss_source == GnssSource::kTruth) {
    if (const std::optional<TruthGnssFix> fix = truth_fixes_->At(kf.t_ns)) {
      graph_.AddGnss(k, fix->p_w, fix->cov);
      ++gnss_factors_;
    }
    return;
  }
  // The log's fixes: the latest one since the previous key frame (the first key frame takes one
  // from up to 0.1 s before it), moved to the key frame's time by the lidar odometry between the
  // two instants (a few decimetres at most, so the drift of the odometry does not matter).
  const int64_t from_ns = k == 0 ? kf.t_ns - SecToNs(0.1) : graph_.State(k - 1).t_ns + 1;
  const std::vector<GnssFix>& fixes = ctx_.log->gnss;
  size_t best = ctx_.gnss_world.size();
  while (next_fix_ < ctx_.gnss_world.size()) {
    const int64_t t = fixes[ctx_.gnss_index[next_fix_]].t_ns;
    if (t > kf.t_ns) break;
    if (t >= from_ns) best = next_fix_;
    ++next_fix_;
  }
  if (best == ctx_.gnss_world.size()) return;
  const GnssFix& fix = fixes[ctx_.gnss_index[best]];
  if (any_fix_ && fix.t_ns - last_fix_ns_ < period_ns - period_ns / 20) return;
  SE3 odo_at_fix;
  Eigen::Vector3d p = ctx_.gnss_world[best];
  if (PoseAt(kf.odometry, fix.t_ns, &odo_at_fix)) {
    p += correction_.q * (kf.odo_body * p_b_a - odo_at_fix * p_b_a);
  }
  // Correlated errors: a fix close behind the previous one adds little new information.
  const double dt_s = any_fix_ ? NsToSec(fix.t_ns - last_fix_ns_) : 0.0;
  const double tau = c.gnss.correlation_time_s, f = c.gnss.correlated_fraction;
  if (tau > 0.0 && f > 0.0) {
    // The slow part in the state: a prior on the first fix's, a transition to each later one.
    const Eigen::Matrix3d cov_err = f * fix.cov_enu;
    graph_.AddGnssWithError(k, p, (1.0 - f) * fix.cov_enu);
    gnss_records_.push_back({k, fix.t_ns, p, fix.cov_enu});
    if (last_error_k_ < 0 || !(dt_s > 0.0)) {
      graph_.AddGnssErrorPrior(k, cov_err);
    } else {
      graph_.AddGnssErrorLink(last_error_k_, k, dt_s, tau, cov_err);
    }
    last_error_k_ = k;
  } else {
    graph_.AddGnss(k, p, GnssCorrelationScale(tau, dt_s) * fix.cov_enu);
  }
  ++gnss_factors_;
  last_fix_ns_ = fix.t_ns;
  any_fix_ = true;
}

std::vector<GnssResidualSample> GraphSession::GnssResiduals() const {
  const Eigen::Vector3d& p_b_a = ctx_.log->extrinsics.p_b_a;
  std::vector<GnssResidualSample> out;
  out.reserve(gnss_records_.size());
  for (const GnssFixRecord& r : gnss_records_) {
    const Eigen::Matrix3d L = SqrtInformationFromCovariance<3>(r.cov, "GNSS fix");
    out.push_back({NsToSec(r.t_ns), L * (r.p_n - graph_.Pose(r.k) * p_b_a)});
  }
  return out;
}

void GraphSession::CalibrateGnssNoise() {
  const GnssDegradationConfig& g = ctx_.config->gnss;
  if (!use_.gnss || !g.calibrate_noise || gnss_records_.empty()) return;
  GnssNoiseCalibration& cal = gnss_noise_;
  cal.attempted = true;
  cal.configured_tau_s = g.correlation_time_s;
  cal.configured_fraction = g.correlated_fraction;
  cal.white_scale_used = 1.0 - g.correlated_fraction;
  cal.correlated_scale_used = g.correlated_fraction;
  cal.tau_s_used = g.correlation_time_s;
  // The residuals size the fixes' error only where the path between them is known better than
  // they are: registered lidar (or an external odometry). Dead reckoning alone (IMU and wheel:
  // the Husky bag) drifts metres over a correlation time, and its drift would be read as the
  // fixes' slow error (there the total was read as 14 times the stated variance, and the key
  // frames kept 2.94 m instead of 2.39 m from the fixes).
  const bool registered =
      (use_.lidar && graph_.NumKeyFrames() > 1) || (use_.odometry && odometry_factors_ > 0);
  if (!registered) {
    notes_.push_back(
        "GNSS noise not calibrated: no lidar or external odometry holds the path between the "
        "fixes, whose residuals would show its drift");
    return;
  }
  GnssNoiseEstimateOptions options;
  options.min_fixes = g.calibration_min_fixes;
  options.min_span_s = kMinSpanInTau * g.correlation_time_s;
  // Said once the estimate is in use, whichever way the rounds end.
  const auto say_used = [&] {
    if (!cal.applied) return;
    char buf[256];
    std::snprintf(buf, sizeof(buf),
                  "GNSS noise split estimated from the fix residuals (gnss.calibrate_noise, %zu "
                  "round(s)): white %.3g and correlated %.3g of the stated covariance, correlation "
                  "time %.3g s (configured: correlated share %.3g, %.3g s)",
                  cal.rounds.size(), cal.white_scale_used, cal.correlated_scale_used,
                  cal.tau_s_used, cal.configured_fraction, cal.configured_tau_s);
    notes_.push_back(buf);
  };
  RunCalibrationRounds(
      ctx_.config->noise.calibration_rounds,
      [&](int round) {
        const GnssNoiseEstimate e = EstimateGnssNoise(GnssResiduals(), options);
        cal.rounds.push_back(e);
        if (!e.valid) {
          notes_.push_back("GNSS noise " +
                           std::string(cal.applied ? "kept from round " + std::to_string(round)
                                                   : "not calibrated") +
                           ": " + e.reason);
          return RoundOutcome::kStopped;
        }
        if (cal.applied && !MovedBy(cal.white_scale_used, e.white_scale, kSettled) &&
            !MovedBy(cal.correlated_scale_used, e.correlated_scale, kSettled) &&
            !MovedBy(cal.tau_s_used, e.tau_s, kSettled)) {
          return RoundOutcome::kSettled;
        }
        // The fixes were added with (1 - f) and the error state with f of the stated covariance.
        graph_.SetCovarianceScale(FactorType::kGnss, e.white_scale / (1.0 - g.correlated_fraction));
        graph_.SetCovarianceScale(FactorType::kGnssError,
                                  e.correlated_scale / g.correlated_fraction);
        graph_.SetGnssCorrelationTime(e.tau_s);
        cal.applied = true;
        cal.white_scale_used = e.white_scale;
        cal.correlated_scale_used = e.correlated_scale;
        cal.tau_s_used = e.tau_s;
        return RoundOutcome::kApplied;
      },
      [&] {
        solves_.push_back(graph_.Optimize(SolveKind::kBatch));
        PullEstimates(0);
      });
  say_used();
}

}  // namespace fusemap::pipeline
