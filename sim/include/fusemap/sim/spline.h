// Uniform cubic B-splines of one scalar over time: C2 (continuous value, rate and acceleration),
// fitted to samples by regularized least squares. The simulator's trajectory is six of them.
#pragma once

#include <vector>

namespace fusemap::sim {

/// Value and its first two time derivatives at one instant.
struct SplineValue {
  double f = 0.0;    ///< value
  double df = 0.0;   ///< d f / dt
  double ddf = 0.0;  ///< d^2 f / dt^2
};

class CubicBSpline {
 public:
  CubicBSpline() = default;
  /// Control points c_0..c_{n-1} (n >= 4); segment i covers [t0 + i*knot, t0 + (i+1)*knot) and
  /// is shaped by c_i..c_{i+3}, so the spline is defined on [t0, t0 + (n-3)*knot].
  CubicBSpline(double t0, double knot, std::vector<double> control);

  /// Least-squares fit to samples (t_k, y_k) on [t_begin, t_end] with knot spacing `knot` and a
  /// penalty `smoothing` * sum (c_{i-1} - 2 c_i + c_{i+1})^2. Throws Error on too few samples.
  static CubicBSpline Fit(const std::vector<double>& t, const std::vector<double>& y,
                          double t_begin, double t_end, double knot, double smoothing);

  /// Evaluates at t (clamped to the domain).
  SplineValue Eval(double t) const;

  /// Adds `c` to the curve (to every control point).
  void Shift(double c) {
    for (double& x : control_) x += c;
  }

  double t_begin() const { return t0_; }
  double t_end() const { return t0_ + knot_ * static_cast<double>(control_.size() - 3); }
  double knot() const { return knot_; }
  const std::vector<double>& control() const { return control_; }

 private:
  double t0_ = 0.0;
  double knot_ = 1.0;
  std::vector<double> control_;
};

}  // namespace fusemap::sim
