#include "motion_run.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "fusemap/core/conventions.h"
#include "fusemap/core/error.h"
#include "fusemap/core/so3.h"
#include "fusemap/preintegration/odometer_preintegration.h"
#include "fusemap/preintegration/rest_noise.h"
#include "standstill_factor.h"

namespace fusemap::pipeline {
namespace {

using Eigen::Matrix3d;
using Eigen::Vector2d;
using Eigen::Vector3d;

// Linear interpolation of a stream's value at t (clamped at the ends).
template <typename T, typename F>
auto Interp(const std::vector<T>& v, int64_t t, F&& value) -> decltype(value(v[0])) {
  auto it =
      std::lower_bound(v.begin(), v.end(), t, [](const T& a, int64_t x) { return a.t_ns < x; });
  if (it == v.begin()) return value(v.front());
  if (it == v.end()) return value(v.back());
  const T& b = *it;
  const T& a = *(it - 1);
  const double s = static_cast<double>(t - a.t_ns) / static_cast<double>(b.t_ns - a.t_ns);
  return (1.0 - s) * value(a) + s * value(b);
}

KeyFrameInput MakeKeyFrame(const std::vector<StampedPose>& dr, size_t from, size_t to) {
  KeyFrameInput in;
  in.t_ns = dr[to].t_ns;
  in.odo_body = SE3(dr[to].q, dr[to].p);
  const SE3 prev(dr[from].q, dr[from].p);
  in.T_prev_this = prev.Inverse() * in.odo_body;  // not a lidar measurement: its factor is off
  in.odometry.assign(dr.begin() + static_cast<std::ptrdiff_t>(from),
                     dr.begin() + static_cast<std::ptrdiff_t>(to) + 1);
  return in;
}

}  // namespace

MotionFrames DeadReckon(const MotionConfig& config, const SensorLog& log, const SE3& T_w_b0,
                        const Vector3d& bg) {
  if (log.imu.size() < 2 || log.wheel.size() < 2) {
    throw InputError(log.source, 0, "no lidar and not both IMU and wheel speeds: nothing to map");
  }
  const int64_t lo = std::max(log.imu.front().t_ns, log.wheel.front().t_ns);
  const int64_t hi = std::min(log.imu.back().t_ns, log.wheel.back().t_ns);
  if (hi <= lo) throw InputError(log.source, 0, "the IMU and wheel streams do not overlap");
  std::vector<OdometerSample> s;
  try {
    s = SliceOdometer(log.imu, log.wheel, lo, hi);
  } catch (const Error& e) {
    throw InputError(log.source, 0, std::string("IMU + wheel dead reckoning: ") + e.what());
  }
  const Matrix3d R_b_o = log.extrinsics.T_b_o.q.toRotationMatrix();
  MotionFrames out;
  out.dead_reckoning.reserve(s.size());
  Eigen::Quaterniond q = T_w_b0.q;
  Vector3d p = T_w_b0.p;
  out.dead_reckoning.push_back({s.front().t_ns, q, p});
  std::vector<double> distance = {0.0};
  for (size_t k = 1; k < s.size(); ++k) {
    const double dt = NsToSec(s[k].t_ns - s[k - 1].t_ns);
    const Vector3d w = 0.5 * (s[k].gyro + s[k - 1].gyro) - bg;
    const double u = 0.5 * (s[k].speed + s[k - 1].speed);
    const Eigen::Quaterniond q_mid = q * so3::ExpQ(0.5 * w * dt);
    p += q_mid * (R_b_o * Vector3d(u * dt, 0.0, 0.0));
    q = (q * so3::ExpQ(w * dt)).normalized();
    out.dead_reckoning.push_back({s[k].t_ns, q, p});
    distance.push_back(distance.back() + std::abs(u) * dt);
  }
  out.distance_m = distance.back();
  // Key frames: the first sample, then whenever the distance or the time since the last one
  // reaches its threshold, or the vehicle stops or starts (so that a stop is an interval of its
  // own, see standstill_factor.h); the last sample closes the span.
  size_t last = 0;
  out.keyframes.push_back(MakeKeyFrame(out.dead_reckoning, 0, 0));
  const int64_t period_ns = SecToNs(config.keyframe_interval_s);
  bool resting = std::abs(s.front().speed) <= kRestSpeedMps;
  for (size_t k = 1; k < s.size(); ++k) {
    const bool rest = std::abs(s[k].speed) <= kRestSpeedMps;
    const bool changed = rest != resting && s[k].t_ns - s[last].t_ns > SecToNs(0.2);
    if (changed) resting = rest;
    const bool due = distance[k] - distance[last] >= config.keyframe_distance_m ||
                     s[k].t_ns - s[last].t_ns >= period_ns || changed;
    const bool end = k + 1 == s.size() && s[k].t_ns - s[last].t_ns > SecToNs(0.05);
    if (!due && !end) continue;
    out.keyframes.push_back(MakeKeyFrame(out.dead_reckoning, last, k));
    last = k;
  }
  return out;
}

SE3 EstimateWheelFrame(const SensorLog& log) {
  Vector3d up = Vector3d::Zero();
  for (const ImuSample& s : log.imu) up += s.acc;
  if (up.norm() < 1e-9) throw Error("wheel frame: the accelerometer reads nothing");
  up.normalize();
  Vector3d fwd = Vector3d::Zero();
  for (size_t k = 1; k + 1 < log.wheel.size(); ++k) {
    const double dt = NsToSec(log.wheel[k + 1].t_ns - log.wheel[k - 1].t_ns);
    if (!(dt > 0)) continue;
    const double a = (log.wheel[k + 1].speed - log.wheel[k - 1].speed) / dt;
    const Vector3d f =
        Interp(log.imu, log.wheel[k].t_ns, [](const ImuSample& x) -> Vector3d { return x.acc; });
    fwd += a * (f - f.dot(up) * up);
  }
  fwd -= fwd.dot(up) * up;
  if (fwd.norm() < 1e-9) throw Error("wheel frame: the encoder speed never changes");
  fwd.normalize();
  Matrix3d R;
  R.col(0) = fwd;
  R.col(1) = up.cross(fwd);
  R.col(2) = up;
  return SE3(R, Vector3d::Zero());
}

bool AlignToFixes(const SessionContext& ctx, MotionFrames* frames, std::string* note) {
  const Vector3d& p_b_a = ctx.log->extrinsics.p_b_a;
  std::vector<Vector2d> src, dst;
  for (size_t i = 0; i < ctx.gnss_world.size(); ++i) {
    const int64_t t = ctx.log->gnss[ctx.gnss_index[i]].t_ns;
    SE3 T;
    if (!PoseAt(frames->dead_reckoning, t, &T)) continue;
    src.push_back((T * p_b_a).head<2>());
    dst.push_back(ctx.gnss_world[i].head<2>());
  }
  double spread = 0.0;
  for (const Vector2d& d : dst) spread = std::max(spread, (d - dst.front()).norm());
  if (src.size() < 3 || spread < 5.0) {
    *note = "start heading not found: the used fixes span less than 5 m";
    return false;
  }
  Vector2d ms = Vector2d::Zero(), md = Vector2d::Zero();
  for (size_t i = 0; i < src.size(); ++i) {
    ms += src[i] / static_cast<double>(src.size());
    md += dst[i] / static_cast<double>(src.size());
  }
  double c = 0.0, sn = 0.0;
  for (size_t i = 0; i < src.size(); ++i) {
    const Vector2d a = src[i] - ms, b = dst[i] - md;
    c += a.dot(b);
    sn += a.x() * b.y() - a.y() * b.x();
  }
  const double yaw = std::atan2(sn, c);
  const Eigen::Quaterniond q(Eigen::AngleAxisd(yaw, Vector3d::UnitZ()));
  const Vector2d t2 = md - Eigen::Rotation2Dd(yaw) * ms;
  double dz = 0.0;  // height: the mean offset to the fixes
  for (size_t i = 0; i < ctx.gnss_world.size(); ++i) dz += ctx.gnss_world[i].z();
  dz = ctx.gnss_world.empty() ? 0.0 : dz / static_cast<double>(ctx.gnss_world.size());
  const SE3 T_fix(q, Vector3d(t2.x(), t2.y(), dz - frames->dead_reckoning.front().p.z()));
  for (StampedPose& s : frames->dead_reckoning) {
    const SE3 T = T_fix * SE3(s.q, s.p);
    s.q = T.q;
    s.p = T.p;
  }
  for (KeyFrameInput& kf : frames->keyframes) {
    kf.odo_body = T_fix * kf.odo_body;
    for (StampedPose& s : kf.odometry) {
      const SE3 T = T_fix * SE3(s.q, s.p);
      s.q = T.q;
      s.p = T.p;
    }
  }
  char text[200];
  std::snprintf(text, sizeof(text),
                "start heading from the fixes: the dead reckoning rotated by %.1f deg to fit %zu "
                "fixes (initial guess only; the GNSS factors estimate it)",
                yaw * 180.0 / M_PI, src.size());
  *note = text;
  return true;
}

FixDistance HorizontalDistanceToFixes(const std::vector<StampedPose>& trajectory,
                                      const SessionContext& ctx, int64_t from_ns, int64_t to_ns) {
  FixDistance d;
  const Vector3d& p_b_a = ctx.log->extrinsics.p_b_a;
  for (size_t i = 0; i < ctx.gnss_good_world.size(); ++i) {
    const int64_t t = ctx.log->gnss[ctx.gnss_good_index[i]].t_ns;
    SE3 T;
    if (t < from_ns || t > to_ns || !PoseAt(trajectory, t, &T)) continue;
    const double e = ((T * p_b_a).head<2>() - ctx.gnss_good_world[i].head<2>()).norm();
    d.rms_m += e * e;
    d.mean_m += e;
    d.max_m = std::max(d.max_m, e);
    ++d.fixes;
  }
  if (d.fixes > 0) {
    d.rms_m = std::sqrt(d.rms_m / static_cast<double>(d.fixes));
    d.mean_m /= static_cast<double>(d.fixes);
  }
  return d;
}

}  // namespace fusemap::pipeline

namespace fusemap::pipeline {

void ApplyStatedNoise(const SensorLog& log, PipelineConfig* config,
                      std::vector<std::string>* notes) {
  if (!config->noise.from_log) return;
  const StatedNoise& s = log.stated_noise;
  std::string used;
  auto take = [&](double stated, double* value, const char* key) {
    if (!(stated > 0) || !std::isfinite(stated)) return;
    *value = stated;
    char text[96];
    std::snprintf(text, sizeof(text), "%s%s %.3g", used.empty() ? "" : ", ", key, stated);
    used += text;
  };
  take(s.gyro_white, &config->noise.imu.gyro_white, "noise.gyro_white");
  take(s.acc_white, &config->noise.imu.acc_white, "noise.acc_white");
  take(s.wheel_speed, &config->noise.wheel_speed, "noise.wheel_speed");
  take(s.wheel_lateral, &config->noise.wheel_lateral, "noise.wheel_lateral");
  take(s.wheel_vertical, &config->noise.wheel_vertical, "noise.wheel_vertical");
  if (used.empty()) return;
  notes->push_back("noise from the log (noise.from_log): " + used + "; " + s.source +
                   "; the bias random walks are the configured ones");
  if (config->noise.from_rest && (s.gyro_white > 0 || s.acc_white > 0)) {
    ApplyRestNoise(log, config, notes);
  }
}

void ApplyRestNoise(const SensorLog& log, PipelineConfig* config, std::vector<std::string>* notes) {
  RestNoiseOptions options;
  options.rest_speed_mps = kRestSpeedMps;
  const RestNoise r = EstimateRestNoise(log.imu, log.wheel, options);
  if (!r.found) {
    notes->push_back(
        "noise.from_rest: no standstill of 5 s or more (wheel speeds at rest): the "
        "stated IMU densities apply to every axis");
    return;
  }
  config->noise.imu.gyro_white_xyz = r.gyro_white;
  config->noise.imu.acc_white_xyz = r.acc_white;
  const int64_t t0 = log.imu.front().t_ns;
  char text[400];
  std::snprintf(text, sizeof(text),
                "noise.from_rest: per-axis IMU densities from the standstill %.1f-%.1f s (%zu "
                "samples): gyro_white_xyz (%.3g %.3g %.3g) rad/s/sqrt(Hz), acc_white_xyz (%.3g "
                "%.3g %.3g) m/s^2/sqrt(Hz); gyro mean there (%.3g %.3g %.3g) rad/s",
                NsToSec(r.t_start_ns - t0), NsToSec(r.t_end_ns - t0), r.samples, r.gyro_white.x(),
                r.gyro_white.y(), r.gyro_white.z(), r.acc_white.x(), r.acc_white.y(),
                r.acc_white.z(), r.gyro_mean.x(), r.gyro_mean.y(), r.gyro_mean.z());
  notes->push_back(text);
}

}  // namespace fusemap::pipeline
