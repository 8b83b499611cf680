#include "fusemap/frontend/deskew.h"

#include <algorithm>
#include <cmath>

#include "fusemap/core/conventions.h"
#include "fusemap/core/so3.h"

namespace fusemap::frontend {
namespace {
constexpr int kNodes = 65;  // grid nodes over the sweep: 1.6 ms apart for a 0.1 s sweep
}

SweepMotion SweepMotion::ConstantVelocity(const Eigen::Vector3d& v_l,
                                          const Eigen::Vector3d& omega_l, double dt_min,
                                          double dt_max) {
  SweepMotion m;
  if (!(dt_max > dt_min)) return m;
  m.t0_ = dt_min;
  m.step_ = (dt_max - dt_min) / (kNodes - 1);
  m.nodes_.resize(kNodes);
  for (int k = 0; k < kNodes; ++k) {
    const double dt = dt_min + k * m.step_;
    m.nodes_[static_cast<size_t>(k)] = SE3(so3::ExpQ(omega_l * dt), v_l * dt);
  }
  return m;
}

SweepMotion SweepMotion::FromImu(SampleSpan<ImuSample> imu, int64_t t_ref_ns, double dt_min,
                                 double dt_max, const SE3& T_b_l, const Eigen::Vector3d& v_l,
                                 const Eigen::Vector3d& gyro_bias) {
  SweepMotion m;
  if (!(dt_max > dt_min)) return m;
  m.t0_ = dt_min;
  m.step_ = (dt_max - dt_min) / (kNodes - 1);
  m.nodes_.resize(kNodes);
  // Body angular rate at time t (seconds after t_ref), linear between samples, held outside.
  auto rate = [&](double t) -> Eigen::Vector3d {
    if (imu.empty()) return Eigen::Vector3d::Zero();
    const int64_t t_ns = t_ref_ns + SecToNs(t);
    auto it = std::lower_bound(imu.begin(), imu.end(), t_ns,
                               [](const ImuSample& s, int64_t x) { return s.t_ns < x; });
    if (it == imu.begin()) return it->gyro - gyro_bias;
    if (it == imu.end()) return imu.back().gyro - gyro_bias;
    const auto& b = *it;
    const auto& a = *(it - 1);
    const double span = static_cast<double>(b.t_ns - a.t_ns);
    const double u = span > 0 ? static_cast<double>(t_ns - a.t_ns) / span : 0.0;
    return (1.0 - u) * a.gyro + u * b.gyro - gyro_bias;
  };
  // R_bref_bt on the grid, integrated outward from dt = 0 in sub-steps.
  const Eigen::Quaterniond q_b_l = T_b_l.q;
  const int k0 = std::clamp(static_cast<int>(std::lround(-dt_min / m.step_)), 0, kNodes - 1);
  std::vector<Eigen::Quaterniond> R(kNodes, Eigen::Quaterniond::Identity());
  const double t_k0 = dt_min + k0 * m.step_;
  // From t = 0 to the node nearest 0 (mid-point).
  R[static_cast<size_t>(k0)] = so3::ExpQ(rate(0.5 * t_k0) * t_k0);
  for (int k = k0 + 1; k < kNodes; ++k) {
    const double ta = dt_min + (k - 1) * m.step_;
    R[static_cast<size_t>(k)] =
        R[static_cast<size_t>(k - 1)] * so3::ExpQ(rate(ta + 0.5 * m.step_) * m.step_);
  }
  for (int k = k0 - 1; k >= 0; --k) {
    const double tb = dt_min + (k + 1) * m.step_;
    R[static_cast<size_t>(k)] =
        R[static_cast<size_t>(k + 1)] * so3::ExpQ(-rate(tb - 0.5 * m.step_) * m.step_);
  }
  for (int k = 0; k < kNodes; ++k) {
    const double dt = dt_min + k * m.step_;
    // R_lref_lt = R_l_b R_bref_bt R_b_l.
    const Eigen::Quaterniond q = q_b_l.conjugate() * R[static_cast<size_t>(k)] * q_b_l;
    m.nodes_[static_cast<size_t>(k)] = SE3(q, v_l * dt);
  }
  return m;
}

SE3 SweepMotion::At(double dt) const {
  if (nodes_.empty()) return SE3();
  const double x = (dt - t0_) / step_;
  if (x <= 0.0) return nodes_.front();
  if (x >= kNodes - 1) return nodes_.back();
  const int k = static_cast<int>(x);
  const double u = x - k;
  const SE3& a = nodes_[static_cast<size_t>(k)];
  const SE3& b = nodes_[static_cast<size_t>(k + 1)];
  Eigen::Quaterniond q;
  q.coeffs() = (1.0 - u) * a.q.coeffs() + u * (a.q.dot(b.q) < 0 ? -b.q.coeffs() : b.q.coeffs());
  return SE3(q.normalized(), (1.0 - u) * a.p + u * b.p);
}

void AssignAzimuthTimes(LidarScan& scan, double period_s, bool clockwise) {
  const double sign = clockwise ? -1.0 : 1.0;
  const double scale = sign * period_s / (2.0 * M_PI);
  for (auto& p : scan.points) {
    p.dt_s =
        static_cast<float>(scale * std::atan2(static_cast<double>(p.y), static_cast<double>(p.x)));
  }
  scan.has_point_times = true;
}

}  // namespace fusemap::frontend
