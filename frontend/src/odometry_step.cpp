// LidarOdometry::Process and its steps: the prediction, the valid points deskewed, the
// first scan, the registration's outcome (tracked, placed by the prior, skipped, new segment).
#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <cstdint>

#include "fusemap/core/conventions.h"
#include "fusemap/core/so3.h"
#include "fusemap/frontend/elevation.h"
#include "fusemap/frontend/odometry.h"

namespace fusemap::frontend {

namespace {
// Median of the point ranges (a sample of at most ~4k points: only a scale is needed).
double MedianRange(const std::vector<Eigen::Vector3d>& pts) {
  if (pts.empty()) return 0.0;
  const size_t stride = std::max<size_t>(1, pts.size() / 4096);
  std::vector<double> r;
  for (size_t i = 0; i < pts.size(); i += stride) r.push_back(pts[i].norm());
  std::nth_element(r.begin(), r.begin() + static_cast<std::ptrdiff_t>(r.size() / 2), r.end());
  return r[r.size() / 2];
}

OdometryStep Skipped(OdometryStep step, ScanWarning w, int* counter) {
  step.status = ScanStatus::kSkipped;
  step.warning = w;
  ++*counter;
  return step;
}
}  // namespace

SE3 LidarOdometry::Predict(double dt, SampleSpan<ImuSample> imu, const SE3* T_prior_l) const {
  if (!initialized_) return T_w_l0_;
  // Constant velocity, rotation from the gyro when asked; a prior's motion when given.
  SE3 T_delta(so3::ExpQ(omega_l_ * dt), v_l_ * dt);
  if (options_.use_imu && !imu.empty() && dt > 0.0) {
    const SweepMotion between = SweepMotion::FromImu(imu, last_t_ns_, 0.0, dt, options_.T_b_l,
                                                     Eigen::Vector3d::Zero(), gyro_bias_);
    T_delta.q = between.At(dt).q;
  }
  if (T_prior_l != nullptr && prior_last_) T_delta = prior_last_->Inverse() * *T_prior_l;
  return T_last_ * T_delta;
}

namespace {
constexpr size_t kBlock = 8192;  // points per parallel block

// One block of a scan: its valid points and (Add, when they are deskewed) the extremes of their
// times, ties to the earlier point, so that the blocks folded in order give what one pass over
// the scan finds.
struct ValidBlock {
  size_t kept = 0;
  size_t offset = 0;  // of its first valid point among all of the scan's
  float tmin = 0.f, tmax = 0.f;
  void Add(float t) {
    tmin = kept == 0 ? t : std::min(tmin, t);
    tmax = kept == 0 ? t : std::max(tmax, t);
    ++kept;
  }
};

// The blocks' offsets, and their time extremes folded in point order into *all.
void FoldBlocks(std::vector<ValidBlock>* blocks, ValidBlock* all) {
  for (ValidBlock& b : *blocks) {
    b.offset = all->kept;
    if (b.kept == 0) continue;
    all->tmin = all->kept == 0 ? b.tmin : std::min(all->tmin, b.tmin);
    all->tmax = all->kept == 0 ? b.tmax : std::max(all->tmax, b.tmax);
    all->kept += b.kept;
  }
}
}  // namespace

SweepMotion LidarOdometry::Sweep(SampleSpan<ImuSample> imu, int64_t t_ns, float tmin, float tmax,
                                 const Eigen::Vector3d& v_l, const Eigen::Vector3d& omega_l) const {
  return options_.ReadsImu() && !imu.empty()
             ? SweepMotion::FromImu(imu, t_ns, tmin, tmax, options_.T_b_l, v_l, gyro_bias_)
             : SweepMotion::ConstantVelocity(v_l, omega_l, tmin, tmax);
}

void LidarOdometry::ValidPoints(const LidarScan& scan, SampleSpan<ImuSample> imu,
                                ScanPoints* sp) const {
  const double min_range = MinRange(scan);
  const double rmin2 = min_range * min_range;
  const double rmax2 = options_.max_range * options_.max_range;
  const bool have_times = scan.has_point_times;
  const bool derive_times = !have_times && options_.azimuth_times;
  const double az_scale =
      (options_.clockwise ? -1.0 : 1.0) * options_.sweep_period_s / (2.0 * M_PI);
  // Validity and times in parallel blocks; then each valid point, deskewed when it can be, is
  // written in order straight to its place.
  const size_t n_in = scan.points.size();
  std::vector<uint8_t> keep(n_in, 0);
  std::vector<float> t_all(n_in, 0.f);
  std::vector<ValidBlock> blocks((n_in + kBlock - 1) / kBlock);
  // To the scan stamp (constant velocity, or the gyro); the first scan defines the map as it is.
  const bool deskew = options_.deskew && (have_times || derive_times) && initialized_;
  tbb::parallel_for(size_t{0}, blocks.size(), [&](size_t b) {
    ValidBlock block;  // local: the neighbours' blocks share its cache line
    for (size_t i = b * kBlock; i < std::min(n_in, (b + 1) * kBlock); ++i) {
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
      if (deskew) {
        block.Add(t_all[i]);
      } else {
        ++block.kept;
      }
    }
    blocks[b] = block;
  });
  ValidBlock all;
  FoldBlocks(&blocks, &all);
  SweepMotion motion;
  if (deskew && all.kept > 0) motion = Sweep(imu, scan.t_ns, all.tmin, all.tmax, v_l_, omega_l_);
  sp->pts.resize(all.kept);
  sp->intensity.resize(all.kept);
  // Kept for the re-deskews with the scan's own motion (deskew_iterations).
  const bool keep_raw = !motion.IsIdentity() && options_.deskew_iterations > 0;
  if (keep_raw) {
    sp->raw.resize(all.kept);
    sp->t.resize(all.kept);
    sp->tmin = all.tmin;
    sp->tmax = all.tmax;
  }
  // Range and azimuth do not change, so the validity and the times above hold for the shifted
  // point as well.
  const ElevationShift shift(options_.elevation_offset_deg);
  const auto write = [&](size_t b) {
    size_t o = blocks[b].offset;
    for (size_t i = b * kBlock; i < std::min(n_in, (b + 1) * kBlock); ++i) {
      if (!keep[i]) continue;
      const LidarPoint& p = scan.points[i];
      Eigen::Vector3d x(p.x, p.y, p.z);
      if (shift.active()) shift.Apply(&x);
      if (keep_raw) {
        sp->raw[o] = x;
        sp->t[o] = t_all[i];
      }
      sp->pts[o] = motion.IsIdentity() ? x : motion.At(t_all[i]) * x;
      sp->intensity[o++] = std::isfinite(p.intensity) ? p.intensity : 0.f;
    }
  };
  if (motion.IsIdentity()) {  // a copy alone costs less than a parallel loop's hand-over
    for (size_t b = 0; b < blocks.size(); ++b) write(b);
  } else {
    tbb::parallel_for(size_t{0}, blocks.size(), write);
  }
}

OdometryStep LidarOdometry::Process(const LidarScan& scan, SampleSpan<ImuSample> imu,
                                    const SE3* T_prior_l) {
  OdometryStep step;
  step.t_ns = scan.t_ns;
  step.segment = segment_;
  step.num_input = scan.points.size();
  const double dt = initialized_ ? NsToSec(scan.t_ns - last_t_ns_) : 0.0;
  step.T_pred = Predict(dt, imu, T_prior_l);
  step.T_w_l = step.T_pred;
  if (initialized_ && scan.t_ns <= last_t_ns_) {
    step.T_w_l = T_last_;
    step.T_pred = T_last_;
    return Skipped(step, ScanWarning::kStampNotIncreasing, &warnings_.stamp_not_increasing);
  }

  ScanPoints sp;
  ValidPoints(scan, imu, &sp);
  step.num_dropped = scan.points.size() - sp.pts.size();
  warnings_.dropped_points += step.num_dropped;
  if (sp.pts.empty()) {
    return Skipped(step, ScanWarning::kNoFinitePoints, &warnings_.no_finite_points);
  }

  const std::vector<Eigen::Vector3d> source = Source(sp.pts, &step);
  step.num_source = source.size();
  if (static_cast<int>(source.size()) < options_.min_points) {
    return Skipped(step, ScanWarning::kTooFewPoints, &warnings_.too_few_points);
  }
  if (!initialized_) {
    Initialize(sp, T_prior_l, scan.t_ns, &step);
    return step;
  }

  const bool from_prior = T_prior_l != nullptr && prior_last_;
  const ScanWarning failed = Register(source, from_prior, &step);
  if (failed != ScanWarning::kNone) {
    if (from_prior && options_.place_by_prior) {
      PlaceByPrior(failed, sp, dt, T_prior_l, scan.t_ns, &step);
      return step;
    }
    return Failed(failed, sp, T_prior_l, scan.t_ns, step);
  }
  Redeskew(imu, dt, scan.t_ns, from_prior, &sp, &step);
  if (!step.retried) UpdateGyroBias(imu, dt, step.registration.T_target_source);
  Accept(sp, dt, T_prior_l, scan.t_ns, &step);
  return step;
}

void LidarOdometry::Redeskew(SampleSpan<ImuSample> imu, double dt, int64_t t_ns, bool from_prior,
                             ScanPoints* sp, OdometryStep* step) {
  if (sp->raw.empty() || !(dt > 0.0)) return;
  for (int k = 0; k < options_.deskew_iterations; ++k) {
    // The rate of the step that ends at this scan, as registered: the motion across the sweep
    // from the scan's own poses rather than the step before.
    const SE3 motion = T_last_.Inverse() * step->registration.T_target_source;
    const SweepMotion sweep =
        Sweep(imu, t_ns, sp->tmin, sp->tmax, motion.p / dt, so3::LogQ(motion.q) / dt);
    const size_t n = sp->raw.size();
    tbb::parallel_for(size_t{0}, (n + kBlock - 1) / kBlock, [&](size_t b) {
      for (size_t i = b * kBlock; i < std::min(n, (b + 1) * kBlock); ++i) {
        sp->pts[i] = sweep.At(sp->t[i]) * sp->raw[i];
      }
    });
    const std::vector<Eigen::Vector3d> source = Source(sp->pts, step);
    if (static_cast<int>(source.size()) < options_.min_points) return;
    step->num_source = source.size();
    if (!Refine(source, from_prior, step)) return;
  }
}

void LidarOdometry::Initialize(const ScanPoints& sp, const SE3* T_prior_l, int64_t t_ns,
                               OdometryStep* step) {
  initialized_ = true;
  if (options_.adapt_to_scan && step->source_voxel < options_.source_voxel) {
    // A small scan (its source voxel had to shrink): the local map's voxel and the gate's
    // lever arm follow the size of the scene. Dense scans keep map_voxel and max_range.
    const double median = MedianRange(sp.pts);
    VoxelPlaneMapOptions mo = map_.options();
    mo.voxel_size =
        std::min(options_.map_voxel, std::max(0.25, median / options_.map_voxel_per_range));
    map_ = VoxelPlaneMap(mo);
    gate_range_ = std::min(options_.max_range, options_.map_voxel_per_range * median);
  }
  prior_last_ = T_prior_l ? std::optional<SE3>(*T_prior_l) : std::nullopt;
  StartSegment(sp.pts, sp.intensity, T_w_l0_, t_ns, step);
  step->status = ScanStatus::kInitialized;
}

OdometryStep LidarOdometry::Failed(ScanWarning failed, const ScanPoints& sp, const SE3* T_prior_l,
                                   int64_t t_ns, OdometryStep step) {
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
    StartSegment(sp.pts, sp.intensity, step.T_pred, t_ns, &step);
    step.status = ScanStatus::kSkipped;
    step.warning = ScanWarning::kNewSegment;
    return step;
  }
  return Skipped(step, failed,
                 failed == ScanWarning::kImplausibleJump ? &warnings_.implausible_jump
                                                         : &warnings_.registration_failed);
}

void LidarOdometry::PlaceByPrior(ScanWarning failed, const ScanPoints& sp, double dt,
                                 const SE3* T_prior_l, int64_t t_ns, OdometryStep* step) {
  ++warnings_.placed_by_prior;
  consecutive_failures_ = 0;
  step->status = ScanStatus::kPlacedByPrior;
  step->warning = failed;
  step->T_w_l = step->T_pred;
  Moved(step->T_w_l, dt, T_prior_l, t_ns);
  // Always a key frame: the prior's odometry factor carries it in the back end, and its points
  // in the local map give the next scans more to register against.
  AddKeyFrame(sp.pts, sp.intensity, step->T_w_l, t_ns, NewSegmentInformation(), step);
  keyframes_.back().placed_by_prior = true;
}

void LidarOdometry::Moved(const SE3& T_w_l, double dt, const SE3* T_prior_l, int64_t t_ns) {
  const SE3 motion = T_last_.Inverse() * T_w_l;
  last_step_ = motion;
  recent_steps_.push_back(motion.p.norm());
  if (recent_steps_.size() > 5) recent_steps_.pop_front();
  v_l_ = motion.p / dt;
  omega_l_ = so3::LogQ(motion.q) / dt;
  has_velocity_ = true;
  T_last_ = T_w_l;
  prior_last_ = T_prior_l ? std::optional<SE3>(*T_prior_l) : std::nullopt;
  last_t_ns_ = t_ns;
}

void LidarOdometry::Accept(const ScanPoints& sp, double dt, const SE3* T_prior_l, int64_t t_ns,
                           OdometryStep* step) {
  consecutive_failures_ = 0;
  if (step->retried) ++warnings_.recovered;
  const RegistrationResult& reg = step->registration;
  step->num_degenerate = reg.num_degenerate;
  if (reg.num_degenerate > 0) ++warnings_.degenerate;
  // Degenerate directions hold the prediction: its uncertainty is all the key frame has there.
  const double degenerate_sigma =
      T_prior_l != nullptr && prior_last_ ? kPriorDegenerateSigma : step->threshold / 3.0;
  const SE3 dev = step->T_pred.Inverse() * reg.T_target_source;
  const double dev_rot = so3::LogQ(dev.q).norm();

  // Accept: motion model, gate statistics, key frame.
  step->status = ScanStatus::kTracked;
  step->T_w_l = reg.T_target_source;
  const SE3 motion = T_last_.Inverse() * step->T_w_l;
  // The first tracked scan was predicted without a velocity: its deviation says nothing about
  // the motion model and would inflate the gate for a long time.
  if (has_velocity_ && !step->retried && motion.p.norm() > options_.min_motion) {
    const double d = 2.0 * gate_range_ * std::sin(0.5 * dev_rot) + dev.p.norm();
    deviation_sq_sum_ += d * d;
    ++deviation_count_;
  }
  Moved(step->T_w_l, dt, T_prior_l, t_ns);

  const SE3 since_kf = keyframes_.back().T_w_l.Inverse() * step->T_w_l;
  if (since_kf.p.norm() >= options_.keyframe_distance ||
      so3::LogQ(since_kf.q).norm() >= options_.keyframe_angle_deg * M_PI / 180.0) {
    AddKeyFrame(sp.pts, sp.intensity, step->T_w_l, t_ns,
                reg.information + DegenerateInformation(reg, degenerate_sigma), step);
  }
}

}  // namespace fusemap::frontend
