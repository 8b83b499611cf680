#include "fusemap/frontend/time_offset.h"

#include <Eigen/Cholesky>
#include <algorithm>
#include <cmath>
#include <string>

#include "fusemap/core/error.h"
#include "fusemap/core/so3.h"

namespace fusemap::frontend {
namespace {

using Eigen::Quaterniond;
using Eigen::Vector3d;
using Vector4d = Eigen::Vector4d;

// The gyro's rate at t by linear interpolation between the samples around it (imu covers t).
Vector3d RateAt(SampleSpan<ImuSample> imu, size_t k, int64_t t_ns) {
  const ImuSample& a = imu[k];
  const ImuSample& b = imu[k + 1];
  const double s = static_cast<double>(t_ns - a.t_ns) / static_cast<double>(b.t_ns - a.t_ns);
  return a.gyro + s * (b.gyro - a.gyro);
}

// The rotation of the gyro less `bias` over [t0, t1] (mid-point rates between the samples and
// the interpolated ends).
Quaterniond GyroRotation(SampleSpan<ImuSample> imu, int64_t t0, int64_t t1, const Vector3d& bias) {
  // k: the last sample at or before t0.
  size_t k = static_cast<size_t>(
      std::upper_bound(imu.begin(), imu.end(), t0,
                       [](int64_t t, const ImuSample& s) { return t < s.t_ns; }) -
      imu.begin() - 1);
  Quaterniond q = Quaterniond::Identity();
  int64_t t = t0;
  Vector3d w = RateAt(imu, k, t0);
  while (t < t1) {
    const int64_t t_next = std::min(t1, imu[k + 1].t_ns);
    const Vector3d w_next = t_next == imu[k + 1].t_ns ? imu[k + 1].gyro : RateAt(imu, k, t_next);
    const double h = static_cast<double>(t_next - t) * 1e-9;
    q = q * so3::ExpQ((0.5 * (w + w_next) - bias) * h);
    t = t_next;
    w = w_next;
    if (t == imu[k + 1].t_ns && k + 2 < imu.size()) ++k;
  }
  return q.normalized();
}

struct Step {
  double t0_s, t1_s;  // the step's stamps (lidar clock), relative to the first
  Quaterniond dq;     // R_a^T R_b from the lidar odometry
};

// Stacked residuals Log(dq_lidar^T dq_gyro) of the steps at (offset, bias); t_base_ns: the
// stamp the steps' times are relative to.
Eigen::VectorXd Residuals(const std::vector<Step>& steps, SampleSpan<ImuSample> imu,
                          int64_t t_base_ns, const Vector4d& x) {
  const auto at = [&](double t_s) { return t_base_ns + std::llround((t_s - x[0]) * 1e9); };
  Eigen::VectorXd r(3 * static_cast<Eigen::Index>(steps.size()));
  for (size_t i = 0; i < steps.size(); ++i) {
    const Quaterniond g = GyroRotation(imu, at(steps[i].t0_s), at(steps[i].t1_s), x.tail<3>());
    r.segment<3>(3 * static_cast<Eigen::Index>(i)) = so3::LogQ(steps[i].dq.conjugate() * g);
  }
  return r;
}

// Gauss-Newton in (offset, bias) with central-difference Jacobians; returns J^T J at the end.
Eigen::Matrix4d Solve(const std::vector<Step>& steps, SampleSpan<ImuSample> imu, int64_t t_base_ns,
                      const TimeOffsetOptions& o, Vector4d* x) {
  const Vector4d h(1e-4, 1e-5, 1e-5, 1e-5);
  Eigen::Matrix4d JtJ = Eigen::Matrix4d::Zero();
  for (int it = 0; it < o.iterations; ++it) {
    const Eigen::VectorXd r = Residuals(steps, imu, t_base_ns, *x);
    Eigen::MatrixXd J(r.size(), 4);
    for (int c = 0; c < 4; ++c) {
      Vector4d xp = *x, xm = *x;
      xp[c] += h[c];
      xm[c] -= h[c];
      J.col(c) = (Residuals(steps, imu, t_base_ns, xp) - Residuals(steps, imu, t_base_ns, xm)) /
                 (2.0 * h[c]);
    }
    JtJ = J.transpose() * J;
    const Vector4d dx = JtJ.ldlt().solve(-J.transpose() * r);
    if (!dx.allFinite()) break;
    *x += dx;
    (*x)[0] = std::clamp((*x)[0], -o.max_offset_s, o.max_offset_s);
    if (std::abs(dx[0]) < 1e-7 && dx.tail<3>().norm() < 1e-9) break;
  }
  return JtJ;
}

// The gyro averaged over 5 samples about each one (the ends over what there is). A vehicle's
// rate changes over tenths of a second, so the average keeps it, while the white noise it takes
// out would otherwise enter the estimate's sensitivity (the rate's change across a step) and let
// it fit the noise where the rate does not change.
std::vector<ImuSample> SmoothedGyro(SampleSpan<ImuSample> imu) {
  std::vector<ImuSample> out = imu.ToVector();
  const size_t n = imu.size();
  for (size_t i = 0; i < n; ++i) {
    const size_t a = i >= 2 ? i - 2 : 0, b = std::min(n - 1, i + 2);
    Vector3d sum = Vector3d::Zero();
    for (size_t k = a; k <= b; ++k) sum += imu[k].gyro;
    out[i].gyro = sum / static_cast<double>(b - a + 1);
  }
  return out;
}

// How much the rate changes across the steps against what the averaged gyro's noise alone
// gives: the rms of |w(t1) - w(t0)| over the steps, and the same expected from the noise (the
// samples' scatter about their average, per axis, times sqrt(2 / 5) for a difference of two
// 5-sample means).
double ExcitationOverNoise(SampleSpan<ImuSample> raw, const std::vector<ImuSample>& smooth,
                           const std::vector<Step>& steps, int64_t t_base_ns) {
  double hp = 0.0;
  for (size_t i = 0; i < raw.size(); ++i) hp += (raw[i].gyro - smooth[i].gyro).squaredNorm();
  // A sample less its 5-sample mean keeps 4/5 of the white variance.
  const double white_var = hp / static_cast<double>(raw.size()) * 5.0 / 4.0;
  const double noise_var = white_var * 2.0 / 5.0;
  const SampleSpan<ImuSample> s(smooth);
  const auto rate = [&](double t_s) {
    const int64_t t = t_base_ns + std::llround(t_s * 1e9);
    const size_t k = static_cast<size_t>(
        std::upper_bound(s.begin(), s.end(), t,
                         [](int64_t u, const ImuSample& x) { return u < x.t_ns; }) -
        s.begin() - 1);
    return RateAt(s, k, t);
  };
  double change = 0.0;
  for (const Step& st : steps) change += (rate(st.t1_s) - rate(st.t0_s)).squaredNorm();
  change /= static_cast<double>(steps.size());
  return noise_var > 0.0 ? std::sqrt(change / noise_var) : INFINITY;
}

// The standard error of the offset from the residuals rk of the kept steps at the solution:
// s^2 (J^T J)^-1, inflated for the lag-one correlation of consecutive steps' residuals; sets
// e->residual_rad and e->residual_correlation.
double OffsetSigma(const std::vector<Step>& kept, const Eigen::VectorXd& rk,
                   const Eigen::Matrix4d& JtJ, TimeOffsetEstimate* e) {
  const double dof = static_cast<double>(rk.size()) - 4.0;
  const double s2 = rk.squaredNorm() / std::max(1.0, dof);
  // Neighbouring steps share a scan, so their residuals are correlated (a registration error of
  // one scan enters both): the variance of the estimate grows by (1 + rho) / (1 - rho) for a
  // lag-one correlation rho of the residuals (of steps that follow each other).
  double num = 0.0;
  for (size_t i = 1; i < kept.size(); ++i) {
    if (kept[i].t0_s != kept[i - 1].t1_s) continue;
    num += rk.segment<3>(3 * static_cast<Eigen::Index>(i))
               .dot(rk.segment<3>(3 * static_cast<Eigen::Index>(i - 1)));
  }
  const double den = rk.squaredNorm();
  const double rho = std::clamp(den > 0.0 ? num / den : 0.0, 0.0, 0.9);
  e->residual_correlation = rho;
  e->residual_rad = std::sqrt(rk.squaredNorm() / static_cast<double>(rk.size()));
  const Eigen::Matrix4d cov = s2 * (1.0 + rho) / (1.0 - rho) * JtJ.inverse();
  return std::sqrt(std::max(0.0, cov(0, 0)));
}

}  // namespace

TimeOffsetEstimate EstimateTimeOffset(const std::vector<StampedAttitude>& attitudes,
                                      SampleSpan<ImuSample> imu_raw, const TimeOffsetOptions& o) {
  if (attitudes.size() < 2) throw Error("time offset estimate: fewer than 2 registered scans");
  TimeOffsetEstimate e;
  if (imu_raw.size() < 2) {
    e.reason = "no IMU samples";
    return e;
  }
  const int64_t base = attitudes.front().t_ns;
  const auto rel = [base](int64_t t) { return static_cast<double>(t - base) * 1e-9; };
  const double margin = o.max_offset_s + 1e-3;
  const double imu_t0 = rel(imu_raw.front().t_ns) + margin;
  const double imu_t1 = rel(imu_raw.back().t_ns) - margin;
  std::vector<Step> steps;
  for (size_t i = 1; i < attitudes.size(); ++i) {
    if (attitudes[i].t_ns <= attitudes[i - 1].t_ns) {
      throw Error("time offset estimate: scan stamps not increasing at scan " + std::to_string(i));
    }
    const double t0 = rel(attitudes[i - 1].t_ns), t1 = rel(attitudes[i].t_ns);
    if (t1 - t0 > o.max_step_s || t0 < imu_t0 || t1 > imu_t1) continue;
    steps.push_back({t0, t1, attitudes[i - 1].q_w_b.conjugate() * attitudes[i].q_w_b});
  }
  Vector4d x = Vector4d::Zero();
  if (static_cast<int>(steps.size()) < o.min_steps) {
    e.steps = static_cast<int>(steps.size());
    e.reason = "too few registered steps covered by the IMU";
    return e;
  }
  const std::vector<ImuSample> smooth_samples = SmoothedGyro(imu_raw);
  const SampleSpan<ImuSample> imu(smooth_samples);
  e.excitation = ExcitationOverNoise(imu_raw, smooth_samples, steps, base);
  Solve(steps, imu, base, o, &x);
  // Leave out the steps far off the rest (failed registrations), then solve again.
  const Eigen::VectorXd r = Residuals(steps, imu, base, x);
  std::vector<double> norms(steps.size());
  for (size_t i = 0; i < steps.size(); ++i) {
    norms[i] = r.segment<3>(3 * static_cast<Eigen::Index>(i)).norm();
  }
  std::vector<double> sorted = norms;
  std::nth_element(sorted.begin(), sorted.begin() + static_cast<std::ptrdiff_t>(sorted.size() / 2),
                   sorted.end());
  const double gate = o.outlier_factor * sorted[sorted.size() / 2];
  std::vector<Step> kept;
  for (size_t i = 0; i < steps.size(); ++i) {
    if (norms[i] <= gate) kept.push_back(steps[i]);
  }
  e.outliers = static_cast<int>(steps.size() - kept.size());
  e.steps = static_cast<int>(kept.size());
  const Eigen::Matrix4d JtJ = Solve(kept, imu, base, o, &x);
  e.solved = true;
  e.sigma_s = OffsetSigma(kept, Residuals(kept, imu, base, x), JtJ, &e);
  e.raw_offset_s = x[0];
  e.gyro_bias = x.tail<3>();
  if (e.excitation < o.min_excitation) {
    e.reason = "the rate hardly changes across the steps (no turns that start and end)";
  } else if (!std::isfinite(e.sigma_s) || e.sigma_s > o.max_sigma_s) {
    e.reason = "the steps' rotations do not determine it (too little change of rate)";
  } else if (std::abs(x[0]) >= o.max_offset_s) {
    e.reason = "at the edge of the searched interval";
  } else if (std::abs(x[0]) <= 3.0 * e.sigma_s) {
    e.reason = "not more than 3 sigma from 0";
  } else if (std::abs(x[0]) < o.min_offset_s) {
    e.reason = "below the 1 ms floor";
  } else {
    e.significant = true;
    e.offset_s = x[0];
  }
  return e;
}

}  // namespace fusemap::frontend
