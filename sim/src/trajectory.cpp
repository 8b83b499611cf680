#include "fusemap/sim/trajectory.h"

#include <algorithm>
#include <cmath>
#include <sstream>

#include "fusemap/core/error.h"

namespace fusemap::sim {

Eigen::Quaterniond QuatFromRpy(double roll, double pitch, double yaw) {
  return Eigen::Quaterniond(Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()) *
                            Eigen::AngleAxisd(pitch, Eigen::Vector3d::UnitY()) *
                            Eigen::AngleAxisd(roll, Eigen::Vector3d::UnitX()));
}

Eigen::Vector3d RpyFromQuat(const Eigen::Quaterniond& q) {
  const Eigen::Matrix3d R = q.normalized().toRotationMatrix();
  const double pitch = std::asin(std::clamp(-R(2, 0), -1.0, 1.0));
  const double roll = std::atan2(R(2, 1), R(2, 2));
  const double yaw = std::atan2(R(1, 0), R(0, 0));
  return {roll, pitch, yaw};
}

Trajectory Trajectory::Fit(const std::vector<MotionSample>& samples, double knot_s,
                           double smoothing) {
  if (samples.size() < 4) {
    throw Error("trajectory fit needs >= 4 samples, got " + std::to_string(samples.size()));
  }
  const size_t n = samples.size();
  std::vector<double> t(n), x(n), y(n), z(n), r(n), p(n), w(n);
  for (size_t k = 0; k < n; ++k) {
    const MotionSample& s = samples[k];
    if (k > 0 && !(s.t > samples[k - 1].t)) {
      std::ostringstream os;
      os << "trajectory samples must be strictly increasing in time: sample " << k << " at " << s.t
         << " s follows " << samples[k - 1].t << " s";
      throw Error(os.str());
    }
    if (!s.p.allFinite() || !std::isfinite(s.roll + s.pitch + s.yaw)) {
      throw Error("trajectory sample " + std::to_string(k) + " is not finite");
    }
    t[k] = s.t;
    x[k] = s.p.x();
    y[k] = s.p.y();
    z[k] = s.p.z();
    r[k] = s.roll;
    p[k] = s.pitch;
    w[k] = s.yaw;
  }
  const double t0 = t.front(), t1 = t.back();
  Trajectory traj;
  traj.x_ = CubicBSpline::Fit(t, x, t0, t1, knot_s, smoothing);
  traj.y_ = CubicBSpline::Fit(t, y, t0, t1, knot_s, smoothing);
  traj.z_ = CubicBSpline::Fit(t, z, t0, t1, knot_s, smoothing);
  traj.roll_ = CubicBSpline::Fit(t, r, t0, t1, knot_s, smoothing);
  traj.pitch_ = CubicBSpline::Fit(t, p, t0, t1, knot_s, smoothing);
  traj.yaw_ = CubicBSpline::Fit(t, w, t0, t1, knot_s, smoothing);
  traj.t_first_ = t0;
  traj.t_last_ = t1;
  return traj;
}

std::vector<MotionSample> HeadingFromMotion(const std::vector<MotionSample>& samples, double knot_s,
                                            double path_smoothing, double full_speed_mps) {
  if (!(full_speed_mps > 0.0)) {
    throw Error("heading from motion: full_speed_mps must be > 0, got " +
                std::to_string(full_speed_mps));
  }
  const Trajectory path = Trajectory::Fit(samples, knot_s, path_smoothing);  // checks them
  const double v_lo = 0.2 * full_speed_mps;
  std::vector<MotionSample> out = samples;
  for (MotionSample& s : out) {
    const BodyState on_path = path.Eval(s.t);
    s.p = on_path.p;
    const Eigen::Vector3d& v = on_path.v;
    const double v_xy = std::hypot(v.x(), v.y());
    if (v_xy <= v_lo) continue;
    // The body's forward axis along the velocity, or against it when the sample faces away.
    const double heading = std::atan2(v.y(), v.x());
    const double turn = std::remainder(heading - s.yaw, 2.0 * M_PI);  // in [-pi, pi]
    const bool backwards = std::abs(turn) > 0.5 * M_PI;
    const double yaw_turn = backwards ? std::remainder(turn + M_PI, 2.0 * M_PI) : turn;
    const double pitch = std::atan2(backwards ? v.z() : -v.z(), v_xy);
    const double u = std::min(1.0, (v_xy - v_lo) / (full_speed_mps - v_lo));
    const double w = u * u * (3.0 - 2.0 * u);  // smooth step, C1 in the speed
    s.yaw += w * yaw_turn;
    s.pitch += w * (pitch - s.pitch);
  }
  return out;
}

BodyState Trajectory::Eval(double t) const {
  const SplineValue sx = x_.Eval(t), sy = y_.Eval(t), sz = z_.Eval(t);
  const SplineValue sr = roll_.Eval(t), sp = pitch_.Eval(t), sw = yaw_.Eval(t);
  BodyState s;
  s.p = {sx.f, sy.f, sz.f};
  s.v = {sx.df, sy.df, sz.df};
  s.a = {sx.ddf, sy.ddf, sz.ddf};
  s.roll = sr.f;
  s.pitch = sp.f;
  s.yaw = sw.f;
  s.q = QuatFromRpy(sr.f, sp.f, sw.f);
  // Body rate of R = Rz(yaw) Ry(pitch) Rx(roll): omega_b = R^T dR/dt as a vector.
  const double cr = std::cos(sr.f), sr_ = std::sin(sr.f);
  const double cp = std::cos(sp.f), sp_ = std::sin(sp.f);
  s.omega_b = {sr.df - sw.df * sp_, sp.df * cr + sw.df * cp * sr_, -sp.df * sr_ + sw.df * cp * cr};
  return s;
}

void Trajectory::Shift(const Eigen::Vector3d& offset) {
  x_.Shift(offset.x());
  y_.Shift(offset.y());
  z_.Shift(offset.z());
}

SE3 Trajectory::Pose(double t) const {
  const double r = roll_.Eval(t).f, p = pitch_.Eval(t).f, w = yaw_.Eval(t).f;
  return SE3(QuatFromRpy(r, p, w), Eigen::Vector3d(x_.Eval(t).f, y_.Eval(t).f, z_.Eval(t).f));
}

}  // namespace fusemap::sim
