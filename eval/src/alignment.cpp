#include "fusemap/eval/alignment.h"

#include <Eigen/LU>
#include <Eigen/SVD>
#include <limits>

#include "fusemap/core/error.h"

namespace fusemap::eval {

const char* AlignModeName(AlignMode mode) {
  switch (mode) {
    case AlignMode::kNone:
      return "none";
    case AlignMode::kOrigin:
      return "origin";
    case AlignMode::kSE3:
      return "se3";
    case AlignMode::kSim3:
      return "sim3";
  }
  return "?";
}

AlignMode AlignModeFromName(const std::string& name, const std::string& field) {
  if (name == "none") return AlignMode::kNone;
  if (name == "origin") return AlignMode::kOrigin;
  if (name == "se3") return AlignMode::kSE3;
  if (name == "sim3") return AlignMode::kSim3;
  throw ConfigError(field, "unknown alignment '" + name + "' (expected se3, sim3, origin or none)");
}

Eigen::Matrix4d Sim3Transform::Matrix() const {
  Eigen::Matrix4d T = Eigen::Matrix4d::Identity();
  T.topLeftCorner<3, 3>() = s * R;
  T.topRightCorner<3, 1>() = t;
  return T;
}

Eigen::Matrix4d InverseRigid(const Eigen::Matrix4d& T) {
  Eigen::Matrix4d inv = Eigen::Matrix4d::Identity();
  const Eigen::Matrix3d Rt = T.topLeftCorner<3, 3>().transpose();
  inv.topLeftCorner<3, 3>() = Rt;
  inv.topRightCorner<3, 1>() = -Rt * T.topRightCorner<3, 1>();
  return inv;
}

Sim3Transform Umeyama(const Eigen::Matrix3Xd& x, const Eigen::Matrix3Xd& y, bool with_scale) {
  if (x.cols() != y.cols()) throw NumericError("Umeyama: point sets of different sizes");
  const double n = static_cast<double>(x.cols());
  if (x.cols() == 0) throw NumericError("Umeyama: no points");
  // Equations (34)-(43) of Umeyama's paper.
  const Eigen::Vector3d mean_x = x.rowwise().mean();
  const Eigen::Vector3d mean_y = y.rowwise().mean();
  const Eigen::Matrix3Xd xc = x.colwise() - mean_x;
  const Eigen::Matrix3Xd yc = y.colwise() - mean_y;
  const double sigma_x = xc.squaredNorm() / n;
  const Eigen::Matrix3d cov = yc * xc.transpose() / n;
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(cov, Eigen::ComputeFullU | Eigen::ComputeFullV);
  const Eigen::Vector3d& d = svd.singularValues();
  int rank = 0;
  for (int k = 0; k < 3; ++k) rank += d[k] > std::numeric_limits<double>::epsilon() ? 1 : 0;
  if (rank < 2) {
    throw NumericError("Umeyama: degenerate cross-covariance (rank " + std::to_string(rank) +
                       " from " + std::to_string(x.cols()) +
                       " points; needs 3 or more that are not collinear)");
  }
  Eigen::Matrix3d S = Eigen::Matrix3d::Identity();
  if (svd.matrixU().determinant() * svd.matrixV().determinant() < 0.0) S(2, 2) = -1.0;
  Sim3Transform T;
  T.R = svd.matrixU() * S * svd.matrixV().transpose();
  T.s = with_scale ? (d.asDiagonal() * S).trace() / sigma_x : 1.0;
  T.t = mean_y - T.s * T.R * mean_x;
  return T;
}

Sim3Transform ComputeAlignment(const Trajectory& ref, const Trajectory& est, AlignMode mode) {
  if (ref.size() != est.size()) {
    throw NumericError("alignment needs associated trajectories of equal size (" +
                       std::to_string(ref.size()) + " vs " + std::to_string(est.size()) + ")");
  }
  if (mode == AlignMode::kNone) return {};
  if (est.empty()) throw InputError(est.source, 0, "no poses to align");
  if (mode == AlignMode::kOrigin) {
    const Eigen::Matrix4d T0 = ref.T_w_b[0] * InverseRigid(est.T_w_b[0]);
    Sim3Transform T;
    T.R = T0.topLeftCorner<3, 3>();
    T.t = T0.topRightCorner<3, 1>();
    return T;
  }
  Eigen::Matrix3Xd x(3, static_cast<Eigen::Index>(est.size()));
  Eigen::Matrix3Xd y(3, static_cast<Eigen::Index>(ref.size()));
  for (size_t i = 0; i < est.size(); ++i) {
    x.col(static_cast<Eigen::Index>(i)) = est.Position(i);
    y.col(static_cast<Eigen::Index>(i)) = ref.Position(i);
  }
  try {
    return Umeyama(x, y, mode == AlignMode::kSim3);
  } catch (const NumericError& e) {
    throw InputError(est.source, 0,
                     std::string(AlignModeName(mode)) + " alignment is not possible with " +
                         std::to_string(est.size()) + " associated poses: " + e.what());
  }
}

Trajectory ApplyAlignment(const Trajectory& est, const Sim3Transform& T) {
  Trajectory out = est;
  Eigen::Matrix4d A = Eigen::Matrix4d::Identity();
  A.topLeftCorner<3, 3>() = T.R;
  A.topRightCorner<3, 1>() = T.t;
  for (Eigen::Matrix4d& P : out.T_w_b) {
    P.topRightCorner<3, 1>() *= T.s;
    P = (A * P).eval();
  }
  return out;
}

}  // namespace fusemap::eval
