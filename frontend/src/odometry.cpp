#include "fusemap/frontend/odometry.h"

#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <string>

#include "fusemap/core/conventions.h"
#include "fusemap/core/error.h"
#include "fusemap/core/so3.h"
#include "fusemap/frontend/voxel.h"

namespace fusemap::frontend {

const char* ToString(ScanWarning w) {
  switch (w) {
    case ScanWarning::kNone:
      return "none";
    case ScanWarning::kNoFinitePoints:
      return "scan has no finite points within range";
    case ScanWarning::kTooFewPoints:
      return "too few points to register";
    case ScanWarning::kStampNotIncreasing:
      return "scan stamp not after the previous scan";
    case ScanWarning::kRegistrationFailed:
      return "registration failed";
    case ScanWarning::kImplausibleJump:
      return "registration result too far from the prediction";
    case ScanWarning::kNewSegment:
      return "failed again: new local map started at the prediction";
  }
  return "?";
}

std::vector<std::pair<std::string, int>> OdometryWarnings::ByReason() const {
  return {
      {"no_finite_points", no_finite_points},         {"too_few_points", too_few_points},
      {"stamp_not_increasing", stamp_not_increasing}, {"registration_failed", registration_failed},
      {"implausible_jump", implausible_jump},         {"new_segment", new_segment}};
}

namespace {
void RequirePositive(const char* field, double v) {
  if (!(v > 0.0)) throw ConfigError(field, "must be > 0, got " + std::to_string(v));
}

// Median of the point ranges (a sample of at most ~4k points: only a scale is needed).
double MedianRange(const std::vector<Eigen::Vector3d>& pts) {
  if (pts.empty()) return 0.0;
  const size_t stride = std::max<size_t>(1, pts.size() / 4096);
  std::vector<double> r;
  for (size_t i = 0; i < pts.size(); i += stride) r.push_back(pts[i].norm());
  std::nth_element(r.begin(), r.begin() + static_cast<std::ptrdiff_t>(r.size() / 2), r.end());
  return r[r.size() / 2];
}
}  // namespace

Matrix6d NewSegmentInformation() {
  Matrix6d info = Matrix6d::Zero();
  const double rot = 5.0 * M_PI / 180.0;
  info.diagonal() << 1.0, 1.0, 1.0, 1.0 / (rot * rot), 1.0 / (rot * rot), 1.0 / (rot * rot);
  return info;
}

LidarOdometry::LidarOdometry(const OdometryOptions& options, const SE3& T_w_l0)
    : options_(options), T_w_l0_(T_w_l0), map_([&] {
        VoxelPlaneMapOptions mo;
        mo.voxel_size = options.map_voxel;
        mo.min_points = options.map_min_points;
        return mo;
      }()) {
  gate_range_ = options.max_range;
  RequirePositive("source_voxel", options.source_voxel);
  RequirePositive("keyframe_voxel", options.keyframe_voxel);
  RequirePositive("keyframe_distance", options.keyframe_distance);
  RequirePositive("keyframe_angle_deg", options.keyframe_angle_deg);
  RequirePositive("max_range", options.max_range);
  RequirePositive("sweep_period_s", options.sweep_period_s);
  RequirePositive("initial_threshold", options.initial_threshold);
  if (options.local_map_keyframes < 1) {
    throw ConfigError("local_map_keyframes",
                      "must be >= 1, got " + std::to_string(options.local_map_keyframes));
  }
  RequirePositive("min_source_voxel", options.min_source_voxel);
  RequirePositive("map_voxel_per_range", options.map_voxel_per_range);
  RequirePositive("max_jump_translation", options.max_jump_translation);
  RequirePositive("max_jump_rotation_deg", options.max_jump_rotation_deg);
  RequirePositive("retry_yaw_step_deg", options.retry_yaw_step_deg);
  if (options.min_points < 1) {
    throw ConfigError("min_points", "must be >= 1, got " + std::to_string(options.min_points));
  }
  if (options.min_threshold < 0.0 || options.min_threshold > options.initial_threshold) {
    throw ConfigError("min_threshold", "must be in [0, initial_threshold], got " +
                                           std::to_string(options.min_threshold));
  }
  if (options.max_failures_before_reset < 0) {
    throw ConfigError("max_failures_before_reset",
                      "must be >= 0, got " + std::to_string(options.max_failures_before_reset));
  }
  if (options.degeneracy_threshold < 0.0) {
    throw ConfigError("degeneracy_threshold",
                      "must be >= 0, got " + std::to_string(options.degeneracy_threshold));
  }
  if (options.min_range < 0.0 || options.min_range >= options.max_range) {
    throw ConfigError("min_range",
                      "must be in [0, max_range), got " + std::to_string(options.min_range));
  }
}

double LidarOdometry::Threshold() const {
  if (deviation_count_ < 3) return options_.initial_threshold;
  // At most the initial gate: a motion model that misses by more (a hand-held sensor turning
  // jerkily) is better served by the retries than by a gate that takes in every outlier.
  return std::clamp(3.0 * std::sqrt(deviation_sq_sum_ / deviation_count_), options_.min_threshold,
                    options_.initial_threshold);
}

double LidarOdometry::MinRange(const LidarScan& scan) const {
  if (!options_.adapt_to_scan || options_.min_range <= 0.0) return options_.min_range;
  // A sample is enough to see whether min_range would take most of the scan.
  const size_t stride = std::max<size_t>(1, scan.points.size() / 2048);
  std::vector<double> r;
  for (size_t i = 0; i < scan.points.size(); i += stride) {
    const LidarPoint& p = scan.points[i];
    const double d = std::sqrt(double(p.x) * p.x + double(p.y) * p.y + double(p.z) * p.z);
    if (std::isfinite(d) && d <= options_.max_range) r.push_back(d);
  }
  if (r.empty()) return options_.min_range;
  std::nth_element(r.begin(), r.begin() + static_cast<std::ptrdiff_t>(r.size() / 2), r.end());
  const double median = r[r.size() / 2];
  return median < options_.min_range ? 0.3 * median : options_.min_range;
}

std::vector<Eigen::Vector3d> LidarOdometry::Source(const std::vector<Eigen::Vector3d>& pts,
                                                   OdometryStep* step) const {
  double voxel = options_.source_voxel;
  std::vector<Eigen::Vector3d> source = VoxelDownsample(pts, voxel);
  // Only sparse scans (fewer than 10x the target in all) adapt; dense ones keep source_voxel.
  const bool sparse =
      pts.size() < 10 * static_cast<size_t>(std::max(0, options_.target_source_points));
  while (options_.adapt_to_scan && sparse &&
         static_cast<int>(source.size()) < options_.target_source_points &&
         source.size() < pts.size() && voxel > options_.min_source_voxel) {
    voxel = std::max(options_.min_source_voxel, voxel / 1.5);
    source = VoxelDownsample(pts, voxel);
  }
  step->source_voxel = voxel;
  return source;
}

OdometryStep LidarOdometry::Process(const LidarScan& scan, const std::vector<ImuSample>& imu,
                                    const SE3* T_prior_l) {
  OdometryStep step;
  step.t_ns = scan.t_ns;
  step.segment = segment_;
  step.num_input = scan.points.size();
  const double dt = initialized_ ? NsToSec(scan.t_ns - last_t_ns_) : 0.0;
  // Prediction: constant velocity, rotation from the gyro when asked.
  SE3 T_delta(so3::ExpQ(omega_l_ * dt), v_l_ * dt);
  const bool imu_on = options_.use_imu && !imu.empty();
  if (initialized_ && imu_on && dt > 0.0) {
    const SweepMotion between = SweepMotion::FromImu(imu, last_t_ns_, 0.0, dt, options_.T_b_l,
                                                     Eigen::Vector3d::Zero(), options_.gyro_bias);
    T_delta.q = between.At(dt).q;
  }
  if (initialized_ && T_prior_l != nullptr && prior_last_) {
    T_delta = prior_last_->Inverse() * *T_prior_l;
  }
  step.T_pred = initialized_ ? T_last_ * T_delta : T_w_l0_;
  step.T_w_l = step.T_pred;
  auto skip = [&](ScanWarning w, int& counter) {
    step.status = ScanStatus::kSkipped;
    step.warning = w;
    ++counter;
    return step;
  };
  if (initialized_ && scan.t_ns <= last_t_ns_) {
    step.T_w_l = T_last_;
    step.T_pred = T_last_;
    return skip(ScanWarning::kStampNotIncreasing, warnings_.stamp_not_increasing);
  }

  // Valid points (finite, within range) and their times.
  std::vector<Eigen::Vector3d> pts;
  std::vector<float> times, intensity;
  pts.reserve(scan.points.size());
  times.reserve(scan.points.size());
  intensity.reserve(scan.points.size());
  const double min_range = MinRange(scan);
  const double rmin2 = min_range * min_range;
  const double rmax2 = options_.max_range * options_.max_range;
  const bool have_times = scan.has_point_times;
  const bool derive_times = !have_times && options_.azimuth_times;
  const double az_scale =
      (options_.clockwise ? -1.0 : 1.0) * options_.sweep_period_s / (2.0 * M_PI);
  // Validity and times in parallel, then an in-order compaction.
  const size_t n_in = scan.points.size();
  std::vector<uint8_t> keep(n_in, 0);
  std::vector<float> t_all(n_in, 0.f);
  tbb::parallel_for(tbb::blocked_range<size_t>(0, n_in, 8192),
                    [&](const tbb::blocked_range<size_t>& r) {
                      for (size_t i = r.begin(); i < r.end(); ++i) {
                        const LidarPoint& p = scan.points[i];
                        const double x = p.x, y = p.y, z = p.z;
                        const double r2 = x * x + y * y + z * z;
                        if (!std::isfinite(r2) || r2 < rmin2 || r2 > rmax2) continue;
                        if (have_times) {
                          if (!std::isfinite(p.dt_s)) continue;
                          t_all[i] = p.dt_s;
                        } else if (derive_times) {
                          t_all[i] = static_cast<float>(az_scale * std::atan2(y, x));
                        }
                        keep[i] = 1;
                      }
                    });
  for (size_t i = 0; i < n_in; ++i) {
    if (!keep[i]) continue;
    const LidarPoint& p = scan.points[i];
    pts.emplace_back(p.x, p.y, p.z);
    times.push_back(t_all[i]);
    intensity.push_back(std::isfinite(p.intensity) ? p.intensity : 0.f);
  }
  step.num_dropped = scan.points.size() - pts.size();
  warnings_.dropped_points += step.num_dropped;
  if (pts.empty()) return skip(ScanWarning::kNoFinitePoints, warnings_.no_finite_points);

  // Deskew to the scan stamp.
  if (options_.deskew && (have_times || derive_times) && initialized_) {
    float tmin = times[0], tmax = times[0];
    for (float t : times) {
      tmin = std::min(tmin, t);
      tmax = std::max(tmax, t);
    }
    const SweepMotion motion = imu_on
                                   ? SweepMotion::FromImu(imu, scan.t_ns, tmin, tmax,
                                                          options_.T_b_l, v_l_, options_.gyro_bias)
                                   : SweepMotion::ConstantVelocity(v_l_, omega_l_, tmin, tmax);
    DeskewPoints(pts, times, motion);
  }

  const std::vector<Eigen::Vector3d> source = Source(pts, &step);
  step.num_source = source.size();
  if (static_cast<int>(source.size()) < options_.min_points) {
    return skip(ScanWarning::kTooFewPoints, warnings_.too_few_points);
  }

  if (!initialized_) {
    initialized_ = true;
    if (options_.adapt_to_scan && step.source_voxel < options_.source_voxel) {
      // A small scan (its source voxel had to shrink): the local map's voxel and the gate's
      // lever arm follow the size of the scene. Dense scans keep map_voxel and max_range.
      const double median = MedianRange(pts);
      VoxelPlaneMapOptions mo = map_.options();
      mo.voxel_size =
          std::min(options_.map_voxel, std::max(0.25, median / options_.map_voxel_per_range));
      map_ = VoxelPlaneMap(mo);
      gate_range_ = std::min(options_.max_range, options_.map_voxel_per_range * median);
    }
    prior_last_ = T_prior_l ? std::optional<SE3>(*T_prior_l) : std::nullopt;
    StartSegment(pts, intensity, T_w_l0_, scan.t_ns, &step);
    step.status = ScanStatus::kInitialized;
    return step;
  }

  const ScanWarning failed = Register(source, T_prior_l != nullptr && prior_last_, &step);
  if (failed != ScanWarning::kNone) {
    ++consecutive_failures_;
    if (options_.max_failures_before_reset > 0 &&
        consecutive_failures_ >= options_.max_failures_before_reset) {
      // Lost: a new local map from this scan at its prediction, so tracking goes on from here.
      ++warnings_.new_segment;
      ++segment_;
      v_l_.setZero();
      omega_l_.setZero();
      last_step_ = SE3();
      has_velocity_ = false;
      prior_last_ = T_prior_l ? std::optional<SE3>(*T_prior_l) : std::nullopt;
      StartSegment(pts, intensity, step.T_pred, scan.t_ns, &step);
      step.status = ScanStatus::kSkipped;
      step.warning = ScanWarning::kNewSegment;
      return step;
    }
    return skip(failed, failed == ScanWarning::kImplausibleJump ? warnings_.implausible_jump
                                                                : warnings_.registration_failed);
  }
  consecutive_failures_ = 0;
  if (step.retried) ++warnings_.recovered;
  const RegistrationResult& reg = step.registration;
  step.num_degenerate = reg.num_degenerate;
  if (reg.num_degenerate > 0) ++warnings_.degenerate;
  // Degenerate directions hold the prediction: its uncertainty is all the key frame has there.
  const double degenerate_sigma =
      T_prior_l != nullptr && prior_last_ ? kPriorDegenerateSigma : step.threshold / 3.0;
  const SE3 dev = step.T_pred.Inverse() * reg.T_target_source;
  const double dev_rot = so3::LogQ(dev.q).norm();

  // Accept: motion model, gate statistics, key frame.
  step.status = ScanStatus::kTracked;
  step.T_w_l = reg.T_target_source;
  const SE3 motion = T_last_.Inverse() * step.T_w_l;
  // The first tracked scan was predicted without a velocity: its deviation says nothing about
  // the motion model and would inflate the gate for a long time.
  if (has_velocity_ && !step.retried && motion.p.norm() > options_.min_motion) {
    const double d = 2.0 * gate_range_ * std::sin(0.5 * dev_rot) + dev.p.norm();
    deviation_sq_sum_ += d * d;
    ++deviation_count_;
  }
  last_step_ = motion;
  recent_steps_.push_back(motion.p.norm());
  if (recent_steps_.size() > 5) recent_steps_.pop_front();
  v_l_ = motion.p / dt;
  omega_l_ = so3::LogQ(motion.q) / dt;
  has_velocity_ = true;
  T_last_ = step.T_w_l;
  prior_last_ = T_prior_l ? std::optional<SE3>(*T_prior_l) : std::nullopt;
  last_t_ns_ = scan.t_ns;

  const SE3 since_kf = keyframes_.back().T_w_l.Inverse() * step.T_w_l;
  if (since_kf.p.norm() >= options_.keyframe_distance ||
      so3::LogQ(since_kf.q).norm() >= options_.keyframe_angle_deg * M_PI / 180.0) {
    AddKeyFrame(pts, intensity, step.T_w_l, scan.t_ns,
                reg.information + DegenerateInformation(reg, degenerate_sigma));
    step.keyframe = true;
    step.keyframe_id = keyframes_.back().id;
  }
  return step;
}

void LidarOdometry::StartSegment(const std::vector<Eigen::Vector3d>& pts,
                                 const std::vector<float>& intensity, const SE3& T_w_l,
                                 int64_t t_ns, OdometryStep* step) {
  while (!map_keyframes_.empty()) {
    map_.Remove(map_keyframes_.front());
    map_keyframes_.pop_front();
  }
  ++warnings_.segments;
  consecutive_failures_ = 0;
  T_last_ = T_w_l;
  last_t_ns_ = t_ns;
  step->T_w_l = T_w_l;
  step->segment = segment_;
  AddKeyFrame(pts, intensity, T_w_l, t_ns,
              keyframes_.empty() ? Matrix6d::Zero() : NewSegmentInformation());
  step->keyframe = true;
  step->keyframe_id = keyframes_.back().id;
}

void LidarOdometry::AddKeyFrame(const std::vector<Eigen::Vector3d>& points_l,
                                const std::vector<float>& intensity, const SE3& T_w_l, int64_t t_ns,
                                const Matrix6d& information) {
  KeyFrame kf;
  kf.id = static_cast<int>(keyframes_.size());
  kf.t_ns = t_ns;
  kf.T_w_l = T_w_l;
  kf.information = information;
  kf.T_prev_this = keyframes_.empty() ? SE3() : keyframes_.back().T_w_l.Inverse() * T_w_l;
  kf.segment = segment_;
  if (!options_.keep_keyframe_points && !keyframes_.empty()) {
    std::vector<LidarPoint>().swap(keyframes_.back().points);
  }
  const std::vector<uint32_t> keep = VoxelDownsampleIndices(points_l, options_.keyframe_voxel);
  kf.points.reserve(keep.size());
  for (uint32_t i : keep) {
    LidarPoint p;
    p.x = static_cast<float>(points_l[i].x());
    p.y = static_cast<float>(points_l[i].y());
    p.z = static_cast<float>(points_l[i].z());
    p.intensity = intensity[i];
    kf.points.push_back(p);
  }
  keyframes_.push_back(std::move(kf));

  // Local map: all deskewed points of the key frame, in the map frame.
  std::vector<Eigen::Vector3d> pts_w(points_l.size());
  const Eigen::Matrix3d R = T_w_l.R();
  for (size_t i = 0; i < points_l.size(); ++i) pts_w[i] = R * points_l[i] + T_w_l.p;
  map_keyframes_.push_back(map_.Accumulate(pts_w));
  map_.Add(map_keyframes_.back());
  while (static_cast<int>(map_keyframes_.size()) > options_.local_map_keyframes) {
    map_.Remove(map_keyframes_.front());
    map_keyframes_.pop_front();
  }
  map_.Update();
}

}  // namespace fusemap::frontend
