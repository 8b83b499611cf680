#include "fusemap/eval/reference_check.h"

#include <Eigen/Dense>
#include <algorithm>
#include <array>
#include <cmath>
#include <string>

#include "fusemap/core/error.h"

namespace fusemap::eval {
namespace {

constexpr const char* kWhat = "reference";

double Sec(int64_t ns) { return static_cast<double>(ns) * 1e-9; }

void Validate(const std::vector<ReferenceState>& states, const ReferenceCheckOptions& options) {
  if (!(options.window_s > 0.0) || !std::isfinite(options.window_s)) {
    throw ConfigError("reference_check.window_s", "must be > 0");
  }
  if (!(options.stride_s > 0.0) || !std::isfinite(options.stride_s)) {
    throw ConfigError("reference_check.stride_s", "must be > 0");
  }
  if (!(options.position_correlation_s >= 0.0) || !std::isfinite(options.position_correlation_s)) {
    throw ConfigError("reference_check.position_correlation_s", "must be >= 0");
  }
  if (!(options.white_fraction > 0.0) || !std::isfinite(options.white_fraction)) {
    throw ConfigError("reference_check.white_fraction", "must be > 0");
  }
  if (!(options.sigmas > 0.0) || !std::isfinite(options.sigmas)) {
    throw ConfigError("reference_check.sigmas", "must be > 0");
  }
  if (states.size() < 2) throw InputError(kWhat, 0, "fewer than 2 reference states");
  for (size_t i = 0; i < states.size(); ++i) {
    const ReferenceState& s = states[i];
    const int line = static_cast<int>(i) + 1;
    if (!s.p_w.allFinite() || !s.v_w.allFinite() || !std::isfinite(s.sigma_p_h_m) ||
        !std::isfinite(s.sigma_p_v_m) || !std::isfinite(s.sigma_v_mps)) {
      throw InputError(kWhat, line, "non-finite position, velocity or accuracy");
    }
    if (i > 0 && s.t_ns <= states[i - 1].t_ns) {
      throw InputError(kWhat, line, "stamps not increasing");
    }
  }
}

// Integral of the velocity from state 0 to each state (trapezoid rule).
std::vector<Eigen::Vector3d> IntegratedVelocity(const std::vector<ReferenceState>& s) {
  std::vector<Eigen::Vector3d> out(s.size(), Eigen::Vector3d::Zero());
  for (size_t k = 1; k < s.size(); ++k) {
    out[k] = out[k - 1] + 0.5 * (s[k - 1].v_w + s[k].v_w) * Sec(s[k].t_ns - s[k - 1].t_ns);
  }
  return out;
}

double Median(std::vector<double> v) {
  if (v.empty()) return 0.0;
  const size_t m = v.size() / 2;
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(m), v.end());
  return v[m];
}

}  // namespace

ReferenceCheck CheckReference(const std::vector<ReferenceState>& states,
                              const ReferenceCheckOptions& options) {
  Validate(states, options);
  const std::vector<Eigen::Vector3d> integral = IntegratedVelocity(states);
  const int64_t window_ns = static_cast<int64_t>(std::llround(options.window_s * 1e9));
  const int64_t stride_ns = static_cast<int64_t>(std::llround(options.stride_s * 1e9));
  ReferenceCheck check;
  std::vector<double> horizontal, vertical;
  double worst_ratio = -1.0;
  size_t j = 0;
  int64_t next_start = states.front().t_ns;
  for (size_t i = 0; i < states.size(); ++i) {
    if (states[i].t_ns < next_start) continue;
    next_start = states[i].t_ns + stride_ns;
    j = std::max(j, i);
    while (j < states.size() && states[j].t_ns - states[i].t_ns < window_ns) ++j;
    if (j == states.size()) break;
    const ReferenceState& a = states[i];
    const ReferenceState& b = states[j];
    const Eigen::Vector3d d = (b.p_w - a.p_w) - (integral[j] - integral[i]);
    // Sigma of the difference: both positions, plus the velocity's error over the span taken as a
    // constant bias of sigma_v (the INS velocity error is slow, not white).
    const double span = Sec(b.t_ns - a.t_ns);
    const double sv = std::max(options.min_sigma_v_mps, std::max(a.sigma_v_mps, b.sigma_v_mps));
    auto sp = [&](double x) { return std::max(options.min_sigma_p_m, x); };
    const double var_h = sp(a.sigma_p_h_m) * sp(a.sigma_p_h_m) +
                         sp(b.sigma_p_h_m) * sp(b.sigma_p_h_m) + sv * span * sv * span;
    const double var_v = sp(a.sigma_p_v_m) * sp(a.sigma_p_v_m) +
                         sp(b.sigma_p_v_m) * sp(b.sigma_p_v_m) + sv * span * sv * span;
    ReferenceWindow w;
    w.t_start_ns = a.t_ns;
    w.t_end_ns = b.t_ns;
    w.disagreement_m = d;
    w.horizontal_m = d.head<2>().norm();
    // The horizontal difference has two axes: its norm's 3-sigma-like bound uses sqrt(2) sigma.
    w.allowed_h_m = options.sigmas * std::sqrt(2.0 * var_h);
    w.vertical_m = std::abs(d.z());
    w.allowed_v_m = options.sigmas * std::sqrt(var_v);
    ++check.windows;
    check.rms_m += d.cwiseAbs2();
    horizontal.push_back(w.horizontal_m);
    vertical.push_back(w.vertical_m);
    check.max_horizontal_m = std::max(check.max_horizontal_m, w.horizontal_m);
    check.max_vertical_m = std::max(check.max_vertical_m, w.vertical_m);
    const double ratio = std::max(w.horizontal_m / w.allowed_h_m, w.vertical_m / w.allowed_v_m);
    if (ratio > 1.0) ++check.windows_beyond;
    if (ratio > worst_ratio) {
      worst_ratio = ratio;
      check.worst = w;
    }
  }
  if (check.windows > 0)
    check.rms_m = (check.rms_m / static_cast<double>(check.windows)).cwiseSqrt();
  check.median_horizontal_m = Median(horizontal);
  check.median_vertical_m = Median(vertical);
  return check;
}

std::vector<Eigen::Vector3d> SmoothReference(const std::vector<ReferenceState>& states,
                                             const ReferenceCheckOptions& options) {
  Validate(states, options);
  using Vec2 = Eigen::Vector2d;
  using Mat2 = Eigen::Matrix2d;
  const size_t n = states.size();
  const double tau = options.position_correlation_s;
  std::vector<Eigen::Vector3d> out(n);
  std::vector<Vec2> x_f(n), x_p(n);
  std::vector<Mat2> P_f(n), P_p(n), F(n, Mat2::Identity());
  const Eigen::RowVector2d H(1.0, 1.0);
  for (int axis = 0; axis < 3; ++axis) {
    auto sigma_p = [&](size_t k) {
      const ReferenceState& s = states[k];
      return std::max(options.min_sigma_p_m, axis < 2 ? s.sigma_p_h_m : s.sigma_p_v_m);
    };
    // Forward Kalman filter over [x, b]; x_p / P_p the predictions, x_f / P_f after measuring.
    x_p[0] = Vec2(states[0].p_w[axis], 0.0);
    P_p[0] = Mat2::Zero();
    P_p[0](0, 0) = 1e8;  // the position is unknown before the first measurement
    P_p[0](1, 1) = sigma_p(0) * sigma_p(0);
    for (size_t k = 0; k < n; ++k) {
      if (k > 0) {
        const double dt = Sec(states[k].t_ns - states[k - 1].t_ns);
        const double sv = std::max(options.min_sigma_v_mps,
                                   std::max(states[k - 1].sigma_v_mps, states[k].sigma_v_mps));
        const double phi = tau > 0.0 ? std::exp(-dt / tau) : 0.0;
        F[k] << 1.0, 0.0, 0.0, phi;
        const double sb = sigma_p(k);
        Mat2 Q = Mat2::Zero();
        Q(0, 0) = sv * dt * sv * dt;
        Q(1, 1) = sb * sb * (1.0 - phi * phi);
        const double u = 0.5 * (states[k - 1].v_w[axis] + states[k].v_w[axis]) * dt;
        x_p[k] = F[k] * x_f[k - 1] + Vec2(u, 0.0);
        P_p[k] = F[k] * P_f[k - 1] * F[k].transpose() + Q;
      }
      const double r = options.white_fraction * sigma_p(k);
      const double S = (H * P_p[k] * H.transpose())(0, 0) + std::max(r * r, 1e-12);
      const Vec2 K = P_p[k] * H.transpose() / S;
      x_f[k] = x_p[k] + K * (states[k].p_w[axis] - (H * x_p[k])(0, 0));
      P_f[k] = (Mat2::Identity() - K * H) * P_p[k];
    }
    // Backward pass: x_s(k) = x_f(k) + C (x_s(k+1) - x_p(k+1)), C = P_f(k) F(k+1)^T P_p(k+1)^-1.
    Vec2 x_s = x_f[n - 1];
    out[n - 1][axis] = x_s[0];
    for (size_t k = n - 1; k-- > 0;) {
      const Mat2 C = P_f[k] * F[k + 1].transpose() * P_p[k + 1].inverse();
      x_s = x_f[k] + C * (x_s - x_p[k + 1]);
      out[k][axis] = x_s[0];
    }
  }
  return out;
}

}  // namespace fusemap::eval
