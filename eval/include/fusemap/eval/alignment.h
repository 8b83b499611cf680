// Aligning an estimate to its reference before the error is taken, as evo does: Umeyama's
// least-squares similarity on the positions (with or without scale), or the first poses.
#pragma once

#include <Eigen/Core>
#include <string>

#include "fusemap/core/trajectory.h"

namespace fusemap::eval {

enum class AlignMode {
  kNone,    ///< the estimate as it is
  kOrigin,  ///< T = ref_0 * est_0^-1 (evo's --align_origin)
  kSE3,     ///< Umeyama rotation + translation (evo's -a)
  kSim3,    ///< Umeyama rotation + translation + scale (evo's -as)
};

const char* AlignModeName(AlignMode mode);
/// "none" / "origin" / "se3" / "sim3"; ConfigError(field, ...) on anything else.
AlignMode AlignModeFromName(const std::string& name, const std::string& field);

/// p_ref ~= s * R * p_est + t. For kOrigin, R and t are taken from ref_0 * est_0^-1 as they are.
struct Sim3Transform {
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();
  Eigen::Vector3d t = Eigen::Vector3d::Zero();
  double s = 1.0;
  /// [s R | t; 0 1]
  Eigen::Matrix4d Matrix() const;
};

/// Umeyama (1991) for 3xN point sets x (moved) and y (fixed): minimizes sum |y_i - (s R x_i +
/// t)|^2. Throws NumericError when the cross-covariance has rank < 2 (evo's "degenerate covariance"
/// test: fewer than two singular values above machine epsilon), e.g. fewer than 3 points or
/// collinear ones.
Sim3Transform Umeyama(const Eigen::Matrix3Xd& x, const Eigen::Matrix3Xd& y, bool with_scale);

/// The alignment of `est` onto `ref` (already associated: same size, pose i with pose i).
/// Throws InputError naming the estimate's file when Umeyama has too few or collinear poses.
Sim3Transform ComputeAlignment(const Trajectory& ref, const Trajectory& est, AlignMode mode);

/// evo's order: positions scaled by s, then every pose left-multiplied by [R | t]; kOrigin
/// left-multiplies by ref_0 * est_0^-1.
Trajectory ApplyAlignment(const Trajectory& est, const Sim3Transform& T);

/// [R^T | -R^T p]: the inverse of a rigid transform, through the transpose (evo's se3_inverse).
Eigen::Matrix4d InverseRigid(const Eigen::Matrix4d& T);

}  // namespace fusemap::eval
