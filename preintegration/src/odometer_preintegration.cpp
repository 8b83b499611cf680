#include "fusemap/preintegration/odometer_preintegration.h"

#include <algorithm>
#include <cmath>
#include <sstream>

#include "fusemap/core/conventions.h"
#include "fusemap/core/error.h"
#include "fusemap/core/so3.h"
#include "fusemap/preintegration/imu_samples.h"

namespace fusemap {
namespace {

using Eigen::Matrix3d;
using Eigen::Vector3d;

void CheckDensity(double value, const std::string& field) {
  if (!std::isfinite(value) || value <= 0.0) {
    throw ConfigError(field, "must be finite and > 0, got " + std::to_string(value));
  }
}

// The encoder speed at t_ns, linear between the bracketing samples (wheel covers t_ns).
double SpeedAt(const std::vector<WheelSpeed>& wheel, int64_t t_ns) {
  auto it = std::lower_bound(wheel.begin(), wheel.end(), t_ns,
                             [](const WheelSpeed& w, int64_t t) { return w.t_ns < t; });
  if (it->t_ns == t_ns) return it->speed;
  const WheelSpeed& b = *it;
  const WheelSpeed& a = *(it - 1);
  const double s = static_cast<double>(t_ns - a.t_ns) / static_cast<double>(b.t_ns - a.t_ns);
  return (1.0 - s) * a.speed + s * b.speed;
}

}  // namespace

void OdometerNoise::Validate(const std::string& prefix) const {
  CheckDensity(speed, prefix + ".speed");
  CheckDensity(lateral, prefix + ".lateral");
  CheckDensity(vertical, prefix + ".vertical");
  CheckDensity(gyro_white, prefix + ".gyro_white");
  CheckDensity(gyro_bias_rw, prefix + ".gyro_bias_rw");
  if (!gyro_white_xyz.isZero(0.0)) {
    for (int i = 0; i < 3; ++i) CheckDensity(gyro_white_xyz[i], prefix + ".gyro_white_xyz");
  }
  CheckScaleSigma(gyro_scale_sigma, prefix + ".gyro_scale_sigma");
}

std::vector<OdometerSample> SliceOdometer(SampleSpan<ImuSample> imu,
                                          const std::vector<WheelSpeed>& wheel, int64_t t_i_ns,
                                          int64_t t_j_ns, double max_gap_s) {
  const std::vector<ImuSample> gyro = SliceImu(imu, t_i_ns, t_j_ns);  // checks imu coverage
  if (wheel.empty() || wheel.front().t_ns > t_i_ns || wheel.back().t_ns < t_j_ns) {
    std::ostringstream os;
    os << "wheel speeds do not cover the interval [" << NsToSec(t_i_ns) << ", " << NsToSec(t_j_ns)
       << "] s";
    if (!wheel.empty()) {
      os << " (they span [" << NsToSec(wheel.front().t_ns) << ", " << NsToSec(wheel.back().t_ns)
         << "] s)";
    }
    throw Error(os.str());
  }
  const int64_t max_gap_ns = SecToNs(max_gap_s);
  auto first = std::lower_bound(wheel.begin(), wheel.end(), t_i_ns,
                                [](const WheelSpeed& w, int64_t t) { return w.t_ns < t; });
  if (first != wheel.begin()) --first;
  for (auto it = first; it + 1 != wheel.end() && it->t_ns < t_j_ns; ++it) {
    if ((it + 1)->t_ns <= it->t_ns) {
      throw Error(
          "wheel speeds must be strictly increasing in time: " + std::to_string((it + 1)->t_ns) +
          " ns follows " + std::to_string(it->t_ns) + " ns");
    }
    if ((it + 1)->t_ns - it->t_ns > max_gap_ns) {
      std::ostringstream os;
      os << "gap of " << NsToSec((it + 1)->t_ns - it->t_ns) << " s in the wheel speeds at "
         << NsToSec(it->t_ns) << " s (more than " << max_gap_s << " s)";
      throw Error(os.str());
    }
  }
  std::vector<OdometerSample> out;
  out.reserve(gyro.size());
  for (size_t k = 0; k < gyro.size(); ++k) {
    if (k > 0 && gyro[k].t_ns - gyro[k - 1].t_ns > max_gap_ns) {
      std::ostringstream os;
      os << "gap of " << NsToSec(gyro[k].t_ns - gyro[k - 1].t_ns) << " s in the gyro samples at "
         << NsToSec(gyro[k - 1].t_ns) << " s (more than " << max_gap_s << " s)";
      throw Error(os.str());
    }
    out.push_back({gyro[k].t_ns, gyro[k].gyro, SpeedAt(wheel, gyro[k].t_ns)});
  }
  return out;
}

OdometerPreintegration::OdometerPreintegration(const OdometerNoise& noise, const SE3& T_b_o,
                                               const Vector3d& bg, double scale,
                                               double reintegrate_gyro)
    : noise_(noise),
      T_b_o_(T_b_o),
      R_b_o_(T_b_o.R()),
      lever_hat_(so3::Hat(T_b_o.p)),
      reintegrate_gyro_(reintegrate_gyro),
      bg_(bg),
      scale_(scale) {
  noise_.Validate();
  if (!bg.allFinite()) throw NumericError("odometer pre-integration: non-finite gyro bias");
  if (!std::isfinite(scale) || scale <= 0.0) {
    throw NumericError("odometer pre-integration: scale must be finite and > 0, got " +
                       std::to_string(scale));
  }
  if (!T_b_o.p.allFinite() || !T_b_o.q.coeffs().allFinite()) {
    throw NumericError("odometer pre-integration: T_b_o is not finite");
  }
  Reset();
}

OdometerPreintegration OdometerPreintegration::FromSamples(
    const std::vector<OdometerSample>& samples, const OdometerNoise& noise, const SE3& T_b_o,
    const Vector3d& bg, double scale) {
  if (samples.size() < 2) {
    throw Error("odometer pre-integration needs at least 2 samples, got " +
                std::to_string(samples.size()));
  }
  OdometerPreintegration pre(noise, T_b_o, bg, scale);
  pre.samples_.reserve(samples.size());
  for (const OdometerSample& s : samples) pre.Add(s);
  return pre;
}

void OdometerPreintegration::Reset() {
  dt_ = 0.0;
  distance_ = 0.0;
  alpha_.setZero();
  dq_.setIdentity();
  cov_.setZero();
  d_alpha_d_bg_.setZero();
  d_theta_d_bg_.setZero();
  d_alpha_d_scale_.setZero();
  d_alpha_d_sg_.setZero();
  d_theta_d_sg_.setZero();
}

void OdometerPreintegration::Add(const OdometerSample& sample) {
  if (!sample.gyro.allFinite() || !std::isfinite(sample.speed)) {
    throw NumericError("odometer sample at t = " + std::to_string(sample.t_ns) +
                       " ns is not finite");
  }
  if (!samples_.empty()) {
    const OdometerSample& prev = samples_.back();
    if (sample.t_ns <= prev.t_ns) {
      throw Error("odometer samples must be strictly increasing in time: " +
                  std::to_string(sample.t_ns) + " ns follows " + std::to_string(prev.t_ns) + " ns");
    }
    IntegrateStep(prev, sample);
  }
  samples_.push_back(sample);
}

void OdometerPreintegration::Reintegrate(const Vector3d& bg, double scale) {
  if (!bg.allFinite() || !std::isfinite(scale) || scale <= 0.0) {
    throw NumericError("odometer re-integration at a non-finite bias or a scale <= 0");
  }
  bg_ = bg;
  scale_ = scale;
  Reset();
  for (size_t k = 1; k < samples_.size(); ++k) IntegrateStep(samples_[k - 1], samples_[k]);
}

bool OdometerPreintegration::ReintegrateIfNeeded(const Vector3d& bg, double scale) {
  if ((bg - bg_).norm() <= reintegrate_gyro_) return false;
  Reintegrate(bg, scale);
  return true;
}

void OdometerPreintegration::IntegrateStep(const OdometerSample& a, const OdometerSample& b) {
  const double dt = NsToSec(b.t_ns - a.t_ns);
  const double dt2 = dt * dt;
  const Matrix3d I = Matrix3d::Identity();

  // Nominal mid-point step.
  const Vector3d w_k = a.gyro - bg_;
  const Vector3d w_k1 = b.gyro - bg_;
  const Vector3d w = 0.5 * (w_k + w_k1);
  const Matrix3d R_k = dq_.toRotationMatrix();
  const Eigen::Quaterniond dq_next = (dq_ * so3::ExpQ(w * dt)).normalized();
  const Matrix3d R_k1 = dq_next.toRotationMatrix();
  const Vector3d ex = R_b_o_.col(0);
  const Vector3d vb_k = scale_ * a.speed * ex + lever_hat_ * w_k;
  const Vector3d vb_k1 = scale_ * b.speed * ex + lever_hat_ * w_k1;

  // Error-state transition (math.md), with the lever-arm terms: d v^b / d bg = -[p_b_o]x.
  const Matrix3d V_k = R_k * so3::Hat(vb_k);
  const Matrix3d V_k1 = R_k1 * so3::Hat(vb_k1);
  const Matrix3d E = I - so3::Hat(w) * dt;
  const Matrix3d F_a_t = -0.5 * dt * (V_k + V_k1 * E);
  const Matrix3d F_a_bg = 0.5 * dt2 * V_k1 - 0.5 * dt * (R_k + R_k1) * lever_hat_;

  // Jacobians J <- F J (old values on the right).
  d_alpha_d_bg_ += F_a_t * d_theta_d_bg_ + F_a_bg;
  d_theta_d_bg_ = E * d_theta_d_bg_ - dt * I;
  d_alpha_d_scale_ += 0.5 * dt * (a.speed * R_k + b.speed * R_k1) * ex;
  if (noise_.gyro_scale_sigma > 0.0) {
    // A scale error acts as a bias s (.) (m - b) following the reading: the bias columns times
    // diag(rate), the rotation's at the mid-point rate, the lever arm's per sample.
    d_alpha_d_sg_ +=
        F_a_t * d_theta_d_sg_ + 0.5 * dt2 * V_k1 * w.asDiagonal() -
        0.5 * dt * (R_k * lever_hat_ * w_k.asDiagonal() + R_k1 * lever_hat_ * w_k1.asDiagonal());
    d_theta_d_sg_ = E * d_theta_d_sg_ - dt * Matrix3d(w.asDiagonal());
  }

  // Covariance P <- F P F^T + B Q B^T. 9x9: dense products are cheap enough here.
  Matrix9d F = Matrix9d::Identity();
  F.block<3, 3>(odo::kP, odo::kTheta) = F_a_t;
  F.block<3, 3>(odo::kP, odo::kBg) = F_a_bg;
  F.block<3, 3>(odo::kTheta, odo::kTheta) = E;
  F.block<3, 3>(odo::kTheta, odo::kBg) = -dt * I;
  // Noise [n_v,k (o frame), n_w,k, n_v,k+1, n_w,k+1]; the bias walk is added below.
  Eigen::Matrix<double, 9, 12> B = Eigen::Matrix<double, 9, 12>::Zero();
  B.block<3, 3>(odo::kP, 0) = 0.5 * dt * R_k * R_b_o_;
  B.block<3, 3>(odo::kP, 3) = -0.25 * dt2 * V_k1 + 0.5 * dt * R_k * lever_hat_;
  B.block<3, 3>(odo::kP, 6) = 0.5 * dt * R_k1 * R_b_o_;
  B.block<3, 3>(odo::kP, 9) = -0.25 * dt2 * V_k1 + 0.5 * dt * R_k1 * lever_hat_;
  B.block<3, 3>(odo::kTheta, 3) = 0.5 * dt * I;
  B.block<3, 3>(odo::kTheta, 9) = 0.5 * dt * I;
  // Per-step variances 2 sigma^2 / dt: each raw sample is shared by two steps (header comment).
  Eigen::Matrix<double, 12, 1> q;
  const Vector3d qv(noise_.speed * noise_.speed, noise_.lateral * noise_.lateral,
                    noise_.vertical * noise_.vertical);
  const Vector3d qg = noise_.gyro_white_xyz.isZero(0.0)
                          ? Vector3d::Constant(noise_.gyro_white * noise_.gyro_white)
                          : Vector3d(noise_.gyro_white_xyz.cwiseAbs2());
  q << qv, qg, qv, qg;
  q *= 2.0 / dt;
  cov_ = F * cov_ * F.transpose() + B * q.asDiagonal() * B.transpose();
  cov_.block<3, 3>(odo::kBg, odo::kBg) += (noise_.gyro_bias_rw * noise_.gyro_bias_rw * dt) * I;
  cov_ = 0.5 * (cov_ + cov_.transpose());

  // Nominal deltas last: the Jacobians above are taken at the start of the step.
  alpha_ += 0.5 * dt * (R_k * vb_k + R_k1 * vb_k1);
  dq_ = dq_next;
  dt_ += dt;
  distance_ += 0.5 * dt * scale_ * (std::abs(a.speed) + std::abs(b.speed));
}

Matrix9d OdometerPreintegration::covariance() const {
  if (!(noise_.gyro_scale_sigma > 0.0)) return cov_;
  // The consider term of the gyro scale errors, J_s sigma_s^2 J_s^T (math.md).
  Eigen::Matrix<double, 9, 3> Js = Eigen::Matrix<double, 9, 3>::Zero();
  Js.block<3, 3>(odo::kP, 0) = d_alpha_d_sg_;
  Js.block<3, 3>(odo::kTheta, 0) = d_theta_d_sg_;
  const Matrix9d S = (noise_.gyro_scale_sigma * noise_.gyro_scale_sigma) * Js * Js.transpose();
  return cov_ + 0.5 * (S + S.transpose());
}

Vector3d OdometerPreintegration::CorrectedAlpha(const Vector3d& bg, double scale) const {
  return alpha_ + d_alpha_d_bg_ * (bg - bg_) + d_alpha_d_scale_ * (scale - scale_);
}

Eigen::Quaterniond OdometerPreintegration::CorrectedDeltaQ(const Vector3d& bg) const {
  return (dq_ * so3::ExpQ(d_theta_d_bg_ * (bg - bg_))).normalized();
}

Vector6d OdometerPreintegration::Residual(const SE3& T_w_bi, const SE3& T_w_bj, const Vector3d& bg,
                                          double scale) const {
  Vector6d r;
  r.head<3>() = T_w_bi.q.conjugate() * (T_w_bj.p - T_w_bi.p) - CorrectedAlpha(bg, scale);
  r.tail<3>() = so3::LogQ(CorrectedDeltaQ(bg).conjugate() * T_w_bi.q.conjugate() * T_w_bj.q);
  return r;
}

}  // namespace fusemap
