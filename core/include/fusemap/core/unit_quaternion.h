// A rotation quaternion read from a file: accepted only when it is a unit quaternion to within
// kUnitQuaternionTolerance (text files round their values; the benchmark g2o graphs and the TUM
// trajectories stay below 1e-4), and then normalized. Anything else names the file and line.
#pragma once

#include <Eigen/Geometry>
#include <cmath>
#include <cstdio>
#include <string>

#include "fusemap/core/error.h"

namespace fusemap {

/// Largest accepted | |q| - 1 | of a quaternion read from text.
constexpr double kUnitQuaternionTolerance = 1e-3;

/// The normalized quaternion (w, x, y, z); throws InputError(file, line, ...) when a component is
/// not finite or the norm is off unit length by more than kUnitQuaternionTolerance (which also
/// refuses zero quaternions and ones whose squared norm overflows).
inline Eigen::Quaterniond UnitQuaternionFromFile(double w, double x, double y, double z,
                                                 const std::string& file, int line,
                                                 const std::string& what = "quaternion") {
  if (!std::isfinite(w) || !std::isfinite(x) || !std::isfinite(y) || !std::isfinite(z)) {
    throw InputError(file, line, what + " has a non-finite component");
  }
  const Eigen::Quaterniond q(w, x, y, z);
  const double norm = q.norm();  // inf when the squares overflow
  if (norm == 0.0) throw InputError(file, line, what + " is zero (zero norm)");
  if (!(std::abs(norm - 1.0) <= kUnitQuaternionTolerance)) {
    char text[160];
    std::snprintf(text, sizeof text, " norm %.6g is not 1 (accepted: 1 +- %g)", norm,
                  kUnitQuaternionTolerance);
    throw InputError(file, line, what + text);
  }
  return q.normalized();
}

}  // namespace fusemap
