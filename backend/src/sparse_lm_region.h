// Internal to the back end: the trust region of SparseLm's Levenberg-Marquardt loop
// (sparse_lm.cpp) and the state its iterations carry from one to the next.
#pragma once

#include <algorithm>
#include <cmath>

#include "fusemap/backend/sparse_lm.h"

namespace fusemap::sparse_lm {

struct Region {
  bool gauss_newton = false;  // undamped steps until the first poor or rejected one
  double radius = 0.0;
  double decrease_factor = 2.0;
  double x_norm = -1.0;  // as in Ceres: only known after the first accepted step
  int invalid_steps = 0;
  bool have_factor = false;  // the solver holds a factorization of an earlier iteration

  void EndGaussNewton(const SparseLmOptions& o) {
    gauss_newton = false;
    radius = o.initial_trust_region_radius;
  }
  // Shrinks the region after a rejected or invalid step; true when it has become too small.
  bool Shrink(const SparseLmOptions& o) {
    radius /= decrease_factor;
    decrease_factor *= 2.0;
    return radius <= o.min_trust_region_radius;
  }
  // Grows it after an accepted step of the given quality, as Ceres does.
  void Grow(const SparseLmOptions& o, double quality) {
    radius = std::min(o.max_trust_region_radius,
                      radius / std::max(1.0 / 3.0, 1.0 - std::pow(2.0 * quality - 1.0, 3)));
  }
};

}  // namespace fusemap::sparse_lm
