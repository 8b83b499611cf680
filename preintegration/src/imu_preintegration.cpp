#include "fusemap/preintegration/imu_preintegration.h"

#include <cmath>
#include <sstream>

#include "fusemap/core/error.h"
#include "fusemap/core/so3.h"
#include "fusemap/preintegration/imu_samples.h"

namespace fusemap {
namespace {

using Eigen::Matrix3d;
using Eigen::Vector3d;

bool Finite(const ImuSample& s) { return s.acc.allFinite() && s.gyro.allFinite(); }

}  // namespace

ImuPreintegration::ImuPreintegration(const ImuNoise& noise, const Vector3d& ba, const Vector3d& bg,
                                     ReintegrationThreshold threshold)
    : noise_(noise), threshold_(threshold), ba_(ba), bg_(bg) {
  noise_.Validate();
  if (!ba.allFinite() || !bg.allFinite())
    throw NumericError("IMU pre-integration: non-finite bias");
  Reset();
}

ImuPreintegration ImuPreintegration::FromSamples(const std::vector<ImuSample>& samples,
                                                 const ImuNoise& noise, const Vector3d& ba,
                                                 const Vector3d& bg,
                                                 ReintegrationThreshold threshold) {
  return FromSamples(std::vector<ImuSample>(samples), noise, ba, bg, threshold);
}

ImuPreintegration ImuPreintegration::FromSamples(std::vector<ImuSample>&& samples,
                                                 const ImuNoise& noise, const Vector3d& ba,
                                                 const Vector3d& bg,
                                                 ReintegrationThreshold threshold) {
  if (samples.size() < 2) {
    throw Error("IMU pre-integration needs at least 2 samples, got " +
                std::to_string(samples.size()));
  }
  ImuPreintegration pre(noise, ba, bg, threshold);
  // Checked and integrated in the order Add takes them: the same bits as the copying overload.
  for (size_t k = 0; k < samples.size(); ++k) {
    CheckNext(k > 0 ? &samples[k - 1] : nullptr, samples[k]);
    if (k > 0) pre.IntegrateStep(samples[k - 1], samples[k]);
  }
  pre.samples_ = std::move(samples);
  return pre;
}

ImuPreintegration ImuPreintegration::Between(SampleSpan<ImuSample> stream, int64_t t_i_ns,
                                             int64_t t_j_ns, const ImuNoise& noise,
                                             const Vector3d& ba, const Vector3d& bg,
                                             ReintegrationThreshold threshold) {
  return FromSamples(SliceImu(stream, t_i_ns, t_j_ns), noise, ba, bg, threshold);
}

void ImuPreintegration::Reset() {
  dt_ = 0.0;
  alpha_.setZero();
  beta_.setZero();
  dq_.setIdentity();
  dR_.setIdentity();
  h_last_ = 0.0;
  for (Matrix3d* m : {&P_.gg, &P_.gp, &P_.gb, &P_.g_ba, &P_.g_bg, &P_.pp, &P_.pb, &P_.p_bg, &P_.bb,
                      &P_.b_ba, &P_.b_bg}) {
    m->setZero();
  }
  P_.ba_ba = P_.bg_bg = 0.0;
  d_alpha_d_ba_.setZero();
  d_alpha_d_bg_.setZero();
  d_phi_d_bg_.setZero();
  d_beta_d_ba_.setZero();
  d_beta_d_bg_.setZero();
  for (Matrix3d* m : {&d_alpha_d_sa_, &d_beta_d_sa_, &d_alpha_d_sg_, &d_phi_d_sg_, &d_beta_d_sg_}) {
    m->setZero();
  }
}

void ImuPreintegration::CheckNext(const ImuSample* prev, const ImuSample& sample) {
  if (!Finite(sample)) {
    std::ostringstream os;
    os << "IMU sample at t = " << sample.t_ns << " ns is not finite";
    throw NumericError(os.str());
  }
  if (prev != nullptr && sample.t_ns <= prev->t_ns) {
    std::ostringstream os;
    os << "IMU samples must be strictly increasing in time: " << sample.t_ns << " ns follows "
       << prev->t_ns << " ns";
    throw Error(os.str());
  }
}

void ImuPreintegration::Add(const ImuSample& sample) {
  CheckNext(samples_.empty() ? nullptr : &samples_.back(), sample);
  if (!samples_.empty()) IntegrateStep(samples_.back(), sample);
  samples_.push_back(sample);
}

void ImuPreintegration::Reintegrate(const Vector3d& ba, const Vector3d& bg) {
  ba_ = ba;
  bg_ = bg;
  Reset();
  for (size_t k = 1; k < samples_.size(); ++k) IntegrateStep(samples_[k - 1], samples_[k]);
}

bool ImuPreintegration::ReintegrateIfNeeded(const Vector3d& ba, const Vector3d& bg) {
  if ((ba - ba_).norm() <= threshold_.acc && (bg - bg_).norm() <= threshold_.gyro) return false;
  Reintegrate(ba, bg);
  return true;
}

namespace {
// [v]x M and M [v]x without forming the skew matrix.
inline Matrix3d SkewTimes(const Vector3d& v, const Matrix3d& M) {
  Matrix3d out;
  for (int c = 0; c < 3; ++c) out.col(c) = v.cross(M.col(c));
  return out;
}
inline Matrix3d TimesSkew(const Matrix3d& M, const Vector3d& v) {
  // (M [v]x)^T = -[v]x M^T
  return -SkewTimes(v, M.transpose()).transpose();
}
}  // namespace

// One mid-point step, kept in one piece (about 120 lines): the covariance's block products reuse
// a dozen of the step's terms, which pieces would pass around, and the order of the updates
// (Jacobians and covariance before the nominal deltas) is part of the math.
// NOLINTNEXTLINE(readability-function-size)
void ImuPreintegration::IntegrateStep(const ImuSample& a, const ImuSample& b) {
  const double dt = NsToSec(b.t_ns - a.t_ns);
  const double dt2 = dt * dt;
  const double h = 0.5 * dt;

  // Mid-point integration of the nominal deltas (math.md).
  const Vector3d w = 0.5 * (a.gyro + b.gyro) - bg_;
  Eigen::Quaterniond dq_step;
  Matrix3d G;
  so3::ExpWithRightJacobian(w * dt, &dq_step, nullptr, &G);
  const Matrix3d& R_k = dR_;
  const Eigen::Quaterniond dq_next = (dq_ * dq_step).normalized();
  const Matrix3d R_k1 = dq_next.toRotationMatrix();
  const Vector3d u_k = R_k * (a.acc - ba_);  // specific force in the start frame
  const Vector3d u_k1 = R_k1 * (b.acc - ba_);
  const Vector3d a_mid = 0.5 * (u_k + u_k1);

  // Error-state transition in (alpha, phi, beta, ba, bg), phi = R_k dtheta. math.md's F, with
  // E = I - [w]x dt and J_r(w dt) = I, is first-order in dt; here it is exact: with
  // E = Exp(w dt)^T, G = J_r(w dt) and H = R_k1 G,
  //   F(beta, phi) = -dt/2 (A_k + A_k1 E) R_k^T = -dt [a_mid]x,   F(phi, phi) = I,
  //   F(phi, bg) = R_k1 F(theta, bg) = -dt H,   F(beta, bg) = dt^2/2 A_k1 G = dt^2/2 [u_k1]x H,
  //   F(beta, ba) = -dt/2 (R_k + R_k1),   F(alpha, x) = dt/2 F(beta, x) for x in {phi, ba, bg}.
  // So the bias Jacobians are the exact derivatives of the discrete mid-point map (tests compare
  // them with central differences to 1e-6).
  const Matrix3d H = R_k1 * G;
  const Matrix3d F_b_ba = -h * (R_k + R_k1);
  const Matrix3d F_b_bg = h * dt * SkewTimes(u_k1, H);
  const Matrix3d dtH = dt * H;
  const Vector3d m = -dt * a_mid;  // F(beta, phi) = [m]x

  // Bias Jacobians, J <- F J (right-hand sides use the old values).
  const Matrix3d F_b_p_J = SkewTimes(m, d_phi_d_bg_);
  d_alpha_d_ba_ += dt * d_beta_d_ba_ + h * F_b_ba;
  d_alpha_d_bg_ += h * F_b_p_J + dt * d_beta_d_bg_ + h * F_b_bg;
  d_beta_d_ba_ += F_b_ba;
  d_beta_d_bg_ += F_b_p_J + F_b_bg;
  d_phi_d_bg_ -= dtH;
  if (noise_.HasScaleTerm()) {
    StepScaleJacobians({dt, m, w, a.acc - ba_, b.acc - ba_, R_k, R_k1, dtH, F_b_bg});
  }

  // Covariance P <- F P F^T + B Q B^T by 3x3 blocks in (gamma, phi, beta, ba, bg), see the
  // header. P(phi, ba) = P(ba, bg) = 0 and the bias blocks are multiples of I, so their products
  // are skipped. First M = F P for the rows F changes.
  const CovBlocks& P = P_;
  const double c = h_last_ + h;  // F(gamma, beta)
  // Row gamma: M_g(l) = P(g, l) + c P(b, l).
  const Matrix3d Mg_g = P.gg + c * P.gb.transpose();
  const Matrix3d Mg_p = P.gp + c * P.pb.transpose();
  const Matrix3d Mg_b = P.gb + c * P.bb;
  const Matrix3d Mg_ba = P.g_ba + c * P.b_ba;
  const Matrix3d Mg_bg = P.g_bg + c * P.b_bg;
  // Row phi: M_p(l) = P(p, l) - dt H P(bg, l); M_p(ba) = 0.
  const Matrix3d Mp_p = P.pp - dtH * P.p_bg.transpose();
  const Matrix3d Mp_b = P.pb - dtH * P.b_bg.transpose();
  const Matrix3d Mp_bg = P.p_bg - P.bg_bg * dtH;
  // Row beta: M_b(l) = P(b, l) + [m]x P(p, l) + F_b_ba P(ba, l) + F_b_bg P(bg, l).
  const Matrix3d Mb_p = P.pb.transpose() + SkewTimes(m, P.pp) + F_b_bg * P.p_bg.transpose();
  const Matrix3d Mb_b =
      P.bb + SkewTimes(m, P.pb) + F_b_ba * P.b_ba.transpose() + F_b_bg * P.b_bg.transpose();
  const Matrix3d Mb_ba = P.b_ba + P.ba_ba * F_b_ba;
  const Matrix3d Mb_bg = P.b_bg + SkewTimes(m, P.p_bg) + P.bg_bg * F_b_bg;

  // Then P' = M F^T on and above the diagonal: P'(x, g) = M_x(g) + c M_x(b),
  // P'(x, p) = M_x(p) - M_x(bg) (dt H)^T, P'(x, b) = M_x(b) + M_x(p) [m]x^T + M_x(ba) F_b_ba^T +
  // M_x(bg) F_b_bg^T ([m]x^T = -[m]x).
  CovBlocks Pn;
  Pn.gg = Mg_g + c * Mg_b;
  Pn.gp = Mg_p - Mg_bg * dtH.transpose();
  Pn.gb = Mg_b - TimesSkew(Mg_p, m) + Mg_ba * F_b_ba.transpose() + Mg_bg * F_b_bg.transpose();
  Pn.g_ba = Mg_ba;
  Pn.g_bg = Mg_bg;
  Pn.pp = Mp_p - Mp_bg * dtH.transpose();
  Pn.pb = Mp_b - TimesSkew(Mp_p, m) + Mp_bg * F_b_bg.transpose();
  Pn.p_bg = Mp_bg;
  Pn.bb = Mb_b - TimesSkew(Mb_p, m) + Mb_ba * F_b_ba.transpose() + Mb_bg * F_b_bg.transpose();
  Pn.b_ba = Mb_ba;
  Pn.b_bg = Mb_bg;
  Pn.ba_ba = P.ba_ba + noise_.acc_bias_rw * noise_.acc_bias_rw * dt;
  Pn.bg_bg = P.bg_bg + noise_.gyro_bias_rw * noise_.gyro_bias_rw * dt;

  // Noise, B Q B^T in closed form, with B(phi, n_g) = dt/2 H, B(beta, n_g) = -dt^2/4 [u_k1]x H,
  // B(beta, n_a) = dt/2 R (R R^T = I) and none on gamma. Each raw sample enters two consecutive
  // mid-point steps with weight 1/2, so with per-sample variance sigma^2 / dt the per-step noises
  // must carry 2 sigma^2 / dt for the sum over an interval to have the continuous-time variance
  // (sigma^2 T for the rotation); math.md's sigma^2 / dt gives half.
  // Per-axis densities (ImuNoise::*_white_xyz) replace q I by the diagonal Q of the IMU frame:
  // H Q_g H^T for the gyro, and R_k Q_a R_k^T + R_k1 Q_a R_k1^T (each sample with its own
  // rotation) for the accelerometer. Equal axes keep the scalar expressions below, bit for bit.
  const Eigen::Vector3d sa = noise_.AccWhite(), sg = noise_.GyroWhite();
  const bool iso_a = sa.x() == sa.y() && sa.y() == sa.z();
  const bool iso_g = sg.x() == sg.y() && sg.y() == sg.z();
  const double qa = 2.0 * sa.x() * sa.x() / dt;
  const double qg = 2.0 * sg.x() * sg.x() / dt;
  const Matrix3d N = iso_g ? Matrix3d(H * H.transpose())
                           : Matrix3d(H * (2.0 * sg.cwiseAbs2() / dt).asDiagonal() * H.transpose());
  const double wg = iso_g ? qg : 1.0;         // N already carries Q_g when the axes differ
  const Matrix3d UN = SkewTimes(u_k1, N);     // [u]x H H^T
  const Matrix3d UNU = -TimesSkew(UN, u_k1);  // [u]x H H^T [u]x^T
  Pn.pp += (wg * dt2 / 2.0) * N;
  Pn.pb += (-wg * dt2 * dt / 4.0) * UN.transpose();
  if (iso_a) {
    Pn.bb.diagonal().array() += qa * dt2 / 2.0;
  } else {
    const Eigen::Vector3d q_axes = 2.0 * sa.cwiseAbs2() / dt;
    Pn.bb += (dt2 / 4.0) * (R_k * q_axes.asDiagonal() * R_k.transpose() +
                            R_k1 * q_axes.asDiagonal() * R_k1.transpose());
  }
  Pn.bb += (wg * dt2 * dt2 / 8.0) * UNU;
  P_ = Pn;
  h_last_ = h;

  // Nominal deltas last: the Jacobians above are taken at the start of the step.
  alpha_ += beta_ * dt + 0.5 * a_mid * dt2;
  beta_ += a_mid * dt;
  dq_ = dq_next;
  dR_ = R_k1;
  dt_ += dt;
}

// A scale error s enters each reading like a bias s (.) (m - b) that follows the reading, so its
// step term is the bias column times diag(m - b): the gyro's at the mid-point rate w (the
// mid-point of the two scaled readings), the accelerometer's per sample with its own rotation.
// The propagation through F is the bias Jacobians' (right-hand sides use the old values).
void ImuPreintegration::StepScaleJacobians(const ScaleStep& st) {
  const double h = 0.5 * st.dt;
  const Matrix3d F_b_sa = -h * (st.R_k * st.f_k.asDiagonal() + st.R_k1 * st.f_k1.asDiagonal());
  const Matrix3d F_b_sg = st.F_b_bg * st.w.asDiagonal();
  const Matrix3d F_b_p_J = SkewTimes(st.m, d_phi_d_sg_);
  d_alpha_d_sa_ += st.dt * d_beta_d_sa_ + h * F_b_sa;
  d_beta_d_sa_ += F_b_sa;
  d_alpha_d_sg_ += h * F_b_p_J + st.dt * d_beta_d_sg_ + h * F_b_sg;
  d_beta_d_sg_ += F_b_p_J + F_b_sg;
  d_phi_d_sg_ -= st.dtH * st.w.asDiagonal();
}

Eigen::Matrix<double, 9, 6> ImuPreintegration::ScaleJacobian() const {
  Eigen::Matrix<double, 9, 6> J = Eigen::Matrix<double, 9, 6>::Zero();
  J.block<3, 3>(es::kP, 0) = d_alpha_d_sa_;
  J.block<3, 3>(es::kP, 3) = d_alpha_d_sg_;
  J.block<3, 3>(es::kTheta, 3) = dR_.transpose() * d_phi_d_sg_;
  J.block<3, 3>(es::kV, 0) = d_beta_d_sa_;
  J.block<3, 3>(es::kV, 3) = d_beta_d_sg_;
  return J;
}

Matrix15d ImuPreintegration::covariance() const {
  // Back to (alpha, theta, beta, ba, bg): alpha = gamma + h beta, theta = dR^T phi.
  const double hl = h_last_;
  const Matrix3d Rt = dR_.transpose();
  CovBlocks C = P_;
  const Matrix3d aa = P_.gg + hl * (P_.gb + P_.gb.transpose()) + hl * hl * P_.bb;
  C.gg = 0.5 * (aa + aa.transpose());
  C.gp = (P_.gp + hl * P_.pb.transpose()) * dR_;
  C.gb = P_.gb + hl * P_.bb;
  C.g_ba = P_.g_ba + hl * P_.b_ba;
  C.g_bg = P_.g_bg + hl * P_.b_bg;
  const Matrix3d pp = Rt * P_.pp * dR_;
  C.pp = 0.5 * (pp + pp.transpose());
  C.pb = Rt * P_.pb;
  C.p_bg = Rt * P_.p_bg;
  C.bb = 0.5 * (P_.bb + P_.bb.transpose());

  Matrix15d out = Matrix15d::Zero();
  const Matrix3d* upper[3][5] = {{&C.gg, &C.gp, &C.gb, &C.g_ba, &C.g_bg},
                                 {nullptr, &C.pp, &C.pb, nullptr, &C.p_bg},
                                 {nullptr, nullptr, &C.bb, &C.b_ba, &C.b_bg}};
  for (int r = 0; r < 3; ++r) {
    for (int col = r; col < 5; ++col) {
      if (!upper[r][col]) continue;
      out.block<3, 3>(3 * r, 3 * col) = *upper[r][col];
      if (col != r) out.block<3, 3>(3 * col, 3 * r) = upper[r][col]->transpose();
    }
  }
  out.block<3, 3>(es::kBa, es::kBa) = P_.ba_ba * Matrix3d::Identity();
  out.block<3, 3>(es::kBg, es::kBg) = P_.bg_bg * Matrix3d::Identity();
  if (noise_.HasScaleTerm()) {
    // The consider term of the scale errors, J_s diag(sigma_s^2) J_s^T (math.md).
    const Eigen::Matrix<double, 9, 6> Js = ScaleJacobian();
    Eigen::Matrix<double, 6, 1> var;
    var << Eigen::Vector3d::Constant(noise_.acc_scale_sigma * noise_.acc_scale_sigma),
        Eigen::Vector3d::Constant(noise_.gyro_scale_sigma * noise_.gyro_scale_sigma);
    const Eigen::Matrix<double, 9, 9> S = Js * var.asDiagonal() * Js.transpose();
    out.topLeftCorner<9, 9>() += 0.5 * (S + S.transpose());
  }
  return out;
}

Matrix15d ImuPreintegration::Jacobian() const {
  Matrix15d J = Matrix15d::Identity();
  J.block<3, 3>(es::kP, es::kBa) = d_alpha_d_ba_;
  J.block<3, 3>(es::kP, es::kBg) = d_alpha_d_bg_;
  J.block<3, 3>(es::kTheta, es::kBg) = d_theta_d_bg();
  J.block<3, 3>(es::kV, es::kBa) = d_beta_d_ba_;
  J.block<3, 3>(es::kV, es::kBg) = d_beta_d_bg_;
  return J;
}

Vector3d ImuPreintegration::CorrectedAlpha(const Vector3d& ba, const Vector3d& bg) const {
  return alpha_ + d_alpha_d_ba_ * (ba - ba_) + d_alpha_d_bg_ * (bg - bg_);
}

Vector3d ImuPreintegration::CorrectedBeta(const Vector3d& ba, const Vector3d& bg) const {
  return beta_ + d_beta_d_ba_ * (ba - ba_) + d_beta_d_bg_ * (bg - bg_);
}

Eigen::Quaterniond ImuPreintegration::CorrectedDeltaQ(const Vector3d& bg) const {
  return (dq_ * so3::ExpQ(d_theta_d_bg() * (bg - bg_))).normalized();
}

NavState ImuPreintegration::Predict(const NavState& si) const {
  const Vector3d g = GravityW();
  NavState sj;
  sj.t_ns = si.t_ns + (t_end_ns() - t_start_ns());
  sj.q = (si.q * CorrectedDeltaQ(si.bg)).normalized();
  sj.p = si.p + si.v * dt_ + 0.5 * g * dt_ * dt_ + si.q * CorrectedAlpha(si.ba, si.bg);
  sj.v = si.v + g * dt_ + si.q * CorrectedBeta(si.ba, si.bg);
  sj.ba = si.ba;
  sj.bg = si.bg;
  return sj;
}

Vector15d ImuPreintegration::Residual(const NavState& si, const NavState& sj) const {
  const Vector3d g = GravityW();
  const Eigen::Quaterniond qi_inv = si.q.conjugate();
  Vector15d r;
  r.segment<3>(es::kP) =
      qi_inv * (sj.p - si.p - si.v * dt_ - 0.5 * g * dt_ * dt_) - CorrectedAlpha(si.ba, si.bg);
  r.segment<3>(es::kTheta) = so3::LogQ(CorrectedDeltaQ(si.bg).conjugate() * qi_inv * sj.q);
  r.segment<3>(es::kV) = qi_inv * (sj.v - si.v - g * dt_) - CorrectedBeta(si.ba, si.bg);
  r.segment<3>(es::kBa) = sj.ba - si.ba;
  r.segment<3>(es::kBg) = sj.bg - si.bg;
  return r;
}

}  // namespace fusemap
