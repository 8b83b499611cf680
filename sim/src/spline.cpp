#include "fusemap/sim/spline.h"

#include <Eigen/Sparse>
#include <Eigen/SparseCholesky>
#include <algorithm>
#include <cmath>
#include <sstream>

#include "fusemap/core/error.h"

namespace fusemap::sim {
namespace {

// Uniform cubic B-spline basis at local parameter u in [0, 1], and its u-derivatives.
void Basis(double u, double b[4], double db[4], double ddb[4]) {
  const double u2 = u * u, u3 = u2 * u, v = 1.0 - u;
  b[0] = v * v * v / 6.0;
  b[1] = (3.0 * u3 - 6.0 * u2 + 4.0) / 6.0;
  b[2] = (-3.0 * u3 + 3.0 * u2 + 3.0 * u + 1.0) / 6.0;
  b[3] = u3 / 6.0;
  db[0] = -0.5 * v * v;
  db[1] = 0.5 * (3.0 * u2 - 4.0 * u);
  db[2] = 0.5 * (-3.0 * u2 + 2.0 * u + 1.0);
  db[3] = 0.5 * u2;
  ddb[0] = v;
  ddb[1] = 3.0 * u - 2.0;
  ddb[2] = -3.0 * u + 1.0;
  ddb[3] = u;
}

// Segment index and local parameter of t, clamped to the n_seg segments.
void Locate(double t, double t0, double knot, int n_seg, int* seg, double* u) {
  const double x = std::clamp((t - t0) / knot, 0.0, static_cast<double>(n_seg));
  int i = static_cast<int>(std::floor(x));
  if (i >= n_seg) i = n_seg - 1;
  *seg = i;
  *u = x - static_cast<double>(i);
}

}  // namespace

CubicBSpline::CubicBSpline(double t0, double knot, std::vector<double> control)
    : t0_(t0), knot_(knot), control_(std::move(control)) {
  if (control_.size() < 4 || !(knot_ > 0.0)) {
    std::ostringstream os;
    os << "cubic B-spline needs >= 4 control points and a knot spacing > 0, got " << control_.size()
       << " and " << knot_;
    throw Error(os.str());
  }
}

CubicBSpline CubicBSpline::Fit(const std::vector<double>& t, const std::vector<double>& y,
                               double t_begin, double t_end, double knot, double smoothing) {
  if (t.size() != y.size() || t.size() < 4 || !(t_end > t_begin) || !(knot > 0.0)) {
    std::ostringstream os;
    os << "spline fit needs >= 4 samples (got " << t.size() << ") on an interval of length > 0 "
       << "(got [" << t_begin << ", " << t_end << "]) with knot > 0 (got " << knot << ")";
    throw Error(os.str());
  }
  const int n_seg = std::max(1, static_cast<int>(std::ceil((t_end - t_begin) / knot - 1e-9)));
  const int n = n_seg + 3;
  std::vector<Eigen::Triplet<double>> trip;
  trip.reserve(t.size() * 16 + static_cast<size_t>(n) * 9);
  Eigen::VectorXd rhs = Eigen::VectorXd::Zero(n);
  double b[4], db[4], ddb[4];
  for (size_t k = 0; k < t.size(); ++k) {
    int seg;
    double u;
    Locate(t[k], t_begin, knot, n_seg, &seg, &u);
    Basis(u, b, db, ddb);
    for (int r = 0; r < 4; ++r) {
      rhs[seg + r] += b[r] * y[k];
      for (int c = 0; c < 4; ++c) trip.emplace_back(seg + r, seg + c, b[r] * b[c]);
    }
  }
  // Second-difference penalty (plus a tiny ridge so controls without samples stay defined).
  const double lam = std::max(smoothing, 0.0);
  const double d2[3] = {1.0, -2.0, 1.0};
  for (int i = 0; i + 2 < n; ++i) {
    for (int r = 0; r < 3; ++r) {
      for (int c = 0; c < 3; ++c) trip.emplace_back(i + r, i + c, lam * d2[r] * d2[c]);
    }
  }
  for (int i = 0; i < n; ++i) trip.emplace_back(i, i, 1e-9);
  Eigen::SparseMatrix<double> A(n, n);
  A.setFromTriplets(trip.begin(), trip.end());
  Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>> solver(A);
  if (solver.info() != Eigen::Success) throw NumericError("spline fit: normal equations singular");
  const Eigen::VectorXd c = solver.solve(rhs);
  if (!c.allFinite()) throw NumericError("spline fit: non-finite control points");
  return CubicBSpline(t_begin, knot, std::vector<double>(c.data(), c.data() + n));
}

SplineValue CubicBSpline::Eval(double t) const {
  const int n_seg = static_cast<int>(control_.size()) - 3;
  int seg;
  double u;
  Locate(t, t0_, knot_, n_seg, &seg, &u);
  double b[4], db[4], ddb[4];
  Basis(u, b, db, ddb);
  SplineValue v;
  for (int r = 0; r < 4; ++r) {
    const double c = control_[static_cast<size_t>(seg + r)];
    v.f += b[r] * c;
    v.df += db[r] * c;
    v.ddf += ddb[r] * c;
  }
  v.df /= knot_;
  v.ddf /= knot_ * knot_;
  return v;
}

}  // namespace fusemap::sim
