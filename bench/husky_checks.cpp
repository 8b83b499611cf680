#include "husky_checks.h"

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <vector>

#include "fusemap/core/conventions.h"
#include "fusemap/io/geodetic.h"

namespace fusemap {

using Eigen::Vector2d;

std::vector<AtFix> AtFixes(const SensorLog& log, const Trajectory& kf) {
  const Geodetic origin{log.gnss[0].lat_deg, log.gnss[0].lon_deg, log.gnss[0].alt_m};
  std::vector<AtFix> out;
  for (const GnssFix& g : log.gnss) {
    auto it = std::lower_bound(kf.t_ns.begin(), kf.t_ns.end(), g.t_ns);
    if (it == kf.t_ns.begin() || it == kf.t_ns.end()) continue;
    const size_t i = static_cast<size_t>(it - kf.t_ns.begin());
    const double s = static_cast<double>(g.t_ns - kf.t_ns[i - 1]) /
                     static_cast<double>(kf.t_ns[i] - kf.t_ns[i - 1]);
    AtFix a;
    a.t_s = NsToSec(g.t_ns - log.gnss[0].t_ns);
    a.fix = GeodeticToEnu(origin, {g.lat_deg, g.lon_deg, g.alt_m}).head<2>();
    a.kf = (1.0 - s) * kf.T_w_b[i - 1].block<2, 1>(0, 3) + s * kf.T_w_b[i].block<2, 1>(0, 3);
    a.R_w_b = kf.T_w_b[s < 0.5 ? i - 1 : i].topLeftCorner<3, 3>();
    out.push_back(a);
  }
  return out;
}

Rigid2 FitRigid2(const std::vector<Vector2d>& src, const std::vector<Vector2d>& dst) {
  Vector2d ms = Vector2d::Zero(), md = Vector2d::Zero();
  for (size_t i = 0; i < src.size(); ++i) {
    ms += src[i] / static_cast<double>(src.size());
    md += dst[i] / static_cast<double>(src.size());
  }
  double c = 0, s = 0;
  for (size_t i = 0; i < src.size(); ++i) {
    const Vector2d a = src[i] - ms, b = dst[i] - md;
    c += a.dot(b);
    s += a.x() * b.y() - a.y() * b.x();
  }
  Rigid2 r;
  r.R = Eigen::Rotation2Dd(std::atan2(s, c)).toRotationMatrix();
  r.t = md - r.R * ms;
  return r;
}

void PrintLeverArm(const SensorLog& log, const Trajectory& kf) {
  const std::vector<AtFix> fixes = AtFixes(log, kf);
  if (fixes.size() < 20) return;
  Eigen::Matrix<double, 5, 5> A = Eigen::Matrix<double, 5, 5>::Zero();
  Eigen::Matrix<double, 5, 1> b = Eigen::Matrix<double, 5, 1>::Zero();
  std::vector<Eigen::Matrix<double, 2, 5>> J(fixes.size());
  double before = 0.0;
  for (size_t i = 0; i < fixes.size(); ++i) {
    J[i].leftCols<3>() = fixes[i].R_w_b.topRows<2>();
    J[i].rightCols<2>().setIdentity();
    const Vector2d e = fixes[i].fix - fixes[i].kf;
    A += J[i].transpose() * J[i];
    b += J[i].transpose() * e;
    before += e.squaredNorm();
  }
  // A weak pull of the lever arm to zero: its component along the up axis does not turn the
  // residual (it stays near zero); the horizontal ones see every fix and do not feel it.
  A.topLeftCorner<3, 3>() += Eigen::Matrix3d::Identity();
  const Eigen::Matrix<double, 5, 1> x = A.ldlt().solve(b);
  double after = 0.0;
  for (size_t i = 0; i < fixes.size(); ++i) {
    after += (fixes[i].fix - fixes[i].kf - J[i] * x).squaredNorm();
  }
  const double n = static_cast<double>(fixes.size());
  std::printf(
      "lever arm from the every-fix residuals: l = (%.2f %.2f %.2f) m in the IMU frame (the "
      "up axis unobserved), offset (%.2f %.2f) m; residual rms %.2f -> %.2f m over %zu fixes\n",
      x[0], x[1], x[2], x[3], x[4], std::sqrt(before / n), std::sqrt(after / n), fixes.size());
}

void PrintHeadingLimit(const SensorLog& log, const Trajectory& every_fix, const Trajectory& until,
                       double until_s, double tau_s, double white_share) {
  const std::vector<AtFix> all = AtFixes(log, every_fix);
  std::vector<AtFix> first;
  double var = 0.0;  // per axis, the every-fix residuals
  for (const AtFix& a : all) {
    var += (a.fix - a.kf).squaredNorm() / (2.0 * static_cast<double>(all.size()));
    if (a.t_s <= until_s) first.push_back(a);
  }
  if (first.size() < 10) return;
  // The track of the first fixes: its principal direction, and each fix's place along it.
  Vector2d mean = Vector2d::Zero();
  for (const AtFix& a : first) mean += a.kf / static_cast<double>(first.size());
  Eigen::Matrix2d S = Eigen::Matrix2d::Zero();
  for (const AtFix& a : first) S += (a.kf - mean) * (a.kf - mean).transpose();
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> es(S);
  const Vector2d d = es.eigenvectors().col(1);
  // Lateral offsets y_i = c + theta s_i + e_i, e Gauss-Markov: the GLS variance of theta.
  const int n = static_cast<int>(first.size());
  Eigen::MatrixXd X(n, 2), C(n, n);
  double length = 0.0;
  for (int i = 0; i < n; ++i) {
    X(i, 0) = 1.0;
    X(i, 1) = (first[i].kf - mean).dot(d);
    length = std::max(length, std::abs(X(i, 1)));
    for (int j = 0; j < n; ++j) {
      C(i, j) =
          (1.0 - white_share) * var * std::exp(-std::abs(first[i].t_s - first[j].t_s) / tau_s);
    }
    C(i, i) += white_share * var;
  }
  const Eigen::LDLT<Eigen::MatrixXd> ldlt(C);
  const Eigen::Matrix2d info = X.transpose() * ldlt.solve(X);
  const double sd = std::sqrt(info.inverse()(1, 1));
  // What the run with the first fixes only made of it: its rotation against the every-fix one.
  std::vector<Vector2d> src, dst;
  const std::vector<AtFix> later = AtFixes(log, until);
  for (size_t i = 0; i < later.size() && i < all.size(); ++i) {
    if (later[i].t_s <= until_s || later[i].t_s != all[i].t_s) continue;
    src.push_back(later[i].kf);
    dst.push_back(all[i].kf);
  }
  const Eigen::Matrix2d R = src.size() > 2 ? FitRigid2(src, dst).R : Eigen::Matrix2d::Identity();
  const double angle = std::atan2(R(1, 0), R(0, 0));
  std::printf(
      "heading from the fixes of the first %.0f s: %d fixes along %.0f m, per-axis sigma %.2f m "
      "(every-fix residuals), tau %.1f s, white share %.2f: sd of the fitted heading %.2f deg; "
      "the %.0f-s run is turned by %.2f deg against the every-fix run after %.0f s (%.1f sd)\n",
      until_s, n, 2.0 * length, std::sqrt(var), tau_s, white_share, sd * 180.0 / M_PI, until_s,
      angle * 180.0 / M_PI, until_s, std::abs(angle) / sd);
}

}  // namespace fusemap
