#include "fusemap/frontend/odometry.h"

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
  gyro_bias_ = options.gyro_bias;
  if (options.gyro_bias_window < 1) {
    throw ConfigError("gyro_bias_window",
                      "must be >= 1, got " + std::to_string(options.gyro_bias_window));
  }
  RequirePositive("source_voxel", options.source_voxel);
  RequirePositive("keyframe_voxel", options.keyframe_voxel);
  RequirePositive("keyframe_distance", options.keyframe_distance);
  RequirePositive("keyframe_angle_deg", options.keyframe_angle_deg);
  RequirePositive("max_range", options.max_range);
  if (!(std::abs(options.elevation_offset_deg) <= 10.0)) {
    throw ConfigError("elevation_offset_deg", "must be within [-10, 10] deg, got " +
                                                  std::to_string(options.elevation_offset_deg));
  }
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
  if (options.deskew_iterations < 0 || options.deskew_iterations > 3) {
    throw ConfigError("deskew_iterations",
                      "must be in [0, 3], got " + std::to_string(options.deskew_iterations));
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
              keyframes_.empty() ? Matrix6d::Zero() : NewSegmentInformation(), step);
}

void LidarOdometry::AddKeyFrame(const std::vector<Eigen::Vector3d>& points_l,
                                const std::vector<float>& intensity, const SE3& T_w_l, int64_t t_ns,
                                const Matrix6d& information, OdometryStep* step) {
  KeyFrame kf;
  kf.id = static_cast<int>(keyframes_.size());
  kf.t_ns = t_ns;
  kf.T_w_l = T_w_l;
  kf.information = information;
  kf.T_prev_this = keyframes_.empty() ? SE3() : keyframes_.back().T_w_l.Inverse() * T_w_l;
  kf.segment = segment_;
  // Written once, where they stay: the key frame's own, or the step's to hand on.
  CloudPoints& points = options_.keep_keyframe_points ? kf.points : step->keyframe_points;
  const std::vector<uint32_t> keep = VoxelDownsampleIndices(points_l, options_.keyframe_voxel);
  points.reserve(keep.size());
  for (uint32_t i : keep) {
    points.push_back({static_cast<float>(points_l[i].x()), static_cast<float>(points_l[i].y()),
                      static_cast<float>(points_l[i].z()), intensity[i]});
  }
  step->keyframe = true;
  step->keyframe_id = kf.id;
  keyframes_.push_back(std::move(kf));

  // Local map: all deskewed points of the key frame, moved into the map frame as they are
  // accumulated.
  map_keyframes_.push_back(map_.Accumulate(points_l, T_w_l));
  map_.Add(map_keyframes_.back());
  while (static_cast<int>(map_keyframes_.size()) > options_.local_map_keyframes) {
    map_.Remove(map_keyframes_.front());
    map_keyframes_.pop_front();
  }
  map_.Update();
}

void LidarOdometry::UpdateGyroBias(SampleSpan<ImuSample> imu, double dt, const SE3& T_registered) {
  if (!options_.estimate_gyro_bias || !options_.ReadsImu() || imu.empty() || !(dt > 0.0)) return;
  // The gyro's rotation of the lidar over the step, with the bias in use. With the bias b and
  // the estimate b', it is the true one times Exp((b - b') dt) in the lidar frame, so the
  // difference to the registered rotation, Log(R_gyro^T R_registered), is -(b - b') dt.
  const SweepMotion gyro = SweepMotion::FromImu(imu, last_t_ns_, 0.0, dt, options_.T_b_l,
                                                Eigen::Vector3d::Zero(), gyro_bias_);
  const Eigen::Quaterniond q_registered = (T_last_.Inverse() * T_registered).q;
  const Eigen::Vector3d d_l = so3::LogQ(gyro.At(dt).q.conjugate() * q_registered);
  if (!d_l.allFinite() || d_l.norm() > M_PI / 180.0) return;
  const Eigen::Vector3d left_b = options_.T_b_l.q * (-d_l / dt);  // b - b' in the body frame
  gyro_bias_steps_ = std::min(gyro_bias_steps_ + 1, options_.gyro_bias_window);
  gyro_bias_ += left_b / static_cast<double>(gyro_bias_steps_);
}

}  // namespace fusemap::frontend
