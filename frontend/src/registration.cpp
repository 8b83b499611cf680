#include "fusemap/frontend/registration.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_reduce.h>
#include <tbb/partitioner.h>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <limits>

#include "fusemap/core/so3.h"

namespace fusemap::frontend {
namespace {

struct Accum {
  Matrix6d H = Matrix6d::Zero();
  Vector6d b = Vector6d::Zero();
  double w_r2 = 0.0;  // sum w r^2
  double w_sum = 0.0;
  double r2 = 0.0;  // sum r^2 of the tight inliers (|r| < tight)
  int n = 0;        // correspondences within the gate
  int n_tight = 0;  // of which |r| < tight
  void Join(const Accum& o) {
    H += o.H;
    b += o.b;
    w_r2 += o.w_r2;
    w_sum += o.w_sum;
    r2 += o.r2;
    n += o.n;
    n_tight += o.n_tight;
  }
};

// The nearest plane of each source point, kept across the iterations of one registration. A
// search keeps the kNearest means nearest to the point (within the search radius plus a margin,
// `reach`): every other mean is at least `bound` away. Once the point has moved by D, the nearest
// of the kept means is the nearest of all when it is nearer than bound - D (no other mean can
// have come nearer than that), and the kd-tree is searched again only when it is not. The
// correspondences are the ones a fresh search finds.
class MatchCache {
 public:
  MatchCache(size_t n, double search)
      : entries_(n), search_sq_(search * search), reach_(search + kMargin) {}

  // The index of the plane target whose mean is nearest to q within the search radius, or -1.
  int Nearest(size_t i, const Eigen::Vector3d& q, const VoxelPlaneMap& target) {
    Entry& e = entries_[i];
    if (e.count >= 0) {
      const double clear = e.bound - (q - e.q0).norm();  // no other mean is nearer
      const int t = KeptNearest(e, q, clear, target);
      if (t != kSearch) return t;
    }
    double d2[kNearest];
    e.count = target.NearestK(q, reach_ * reach_, kNearest, e.idx, d2);
    e.q0 = q;
    e.bound = (e.count == kNearest ? std::sqrt(d2[kNearest - 1]) : reach_) - kEpsilon;
    if (e.count == 0 || d2[0] > search_sq_) return -1;
    return e.idx[0];
  }

 private:
  static constexpr int kNearest = 4;
  static constexpr int kSearch = -2;  // the kept means do not decide: search
  // Searched beyond the radius by this much [m], so a point with no mean within the radius
  // keeps that answer while it moves less.
  static constexpr double kMargin = 0.5;
  static constexpr double kEpsilon = 1e-9;  // [m], above the rounding of the distances
  struct Entry {
    Eigen::Vector3d q0 = Eigen::Vector3d::Zero();  // where the point was searched
    double bound = 0.0;                            // every mean not kept is farther [m]
    int count = -1;                                // means kept; -1: not searched yet
    int idx[kNearest] = {};
  };

  // The answer from the kept means, or kSearch when they do not settle it (a near tie between
  // two of them, or a distance within rounding of the search radius, is left to the search).
  int KeptNearest(const Entry& e, const Eigen::Vector3d& q, double clear,
                  const VoxelPlaneMap& target) const {
    if (!(clear > 0.0)) return kSearch;
    double best = std::numeric_limits<double>::infinity(), second = best;
    int t = -1;
    for (int k = 0; k < e.count; ++k) {
      const double d2 = SquaredDistance(q, target.targets()[static_cast<size_t>(e.idx[k])].mean);
      if (d2 < best) {
        second = best;
        best = d2;
        t = e.idx[k];
      } else if (d2 < second) {
        second = d2;
      }
    }
    if (t < 0) return clear > std::sqrt(search_sq_) ? -1 : kSearch;
    if (!(best < clear * clear) || second - best <= 1e-9 * best) return kSearch;
    if (std::abs(best - search_sq_) <= 1e-9 * search_sq_) return kSearch;
    return best <= search_sq_ ? t : -1;
  }
  // The squared distance as the kd-tree computes it (the same sum, in the same order).
  static double SquaredDistance(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
    double r = 0.0;
    for (int d = 0; d < 3; ++d) r += (a[d] - b[d]) * (a[d] - b[d]);
    return r;
  }
  std::vector<Entry> entries_;
  double search_sq_ = 0.0;
  double reach_ = 0.0;
};

// One linearization at T: point-to-plane residual r = n . (T s - m), Jacobian with respect to
// the right perturbation (dp in the source frame, dtheta): [R^T n ; s x R^T n].
Accum Linearize(const std::vector<Eigen::Vector3d>& source, const VoxelPlaneMap& target,
                const SE3& T, double gate, double kernel, double point_noise, double tight,
                MatchCache* matches, size_t stride = 1) {
  const Eigen::Matrix3d R = T.R();
  const double k2 = kernel * kernel;
  const double s2 = point_noise * point_noise;
  // Deterministic reduction: a fixed split tree, so sums do not depend on thread scheduling.
  return tbb::parallel_deterministic_reduce(
      tbb::blocked_range<size_t>(0, (source.size() + stride - 1) / stride, 256), Accum{},
      [&](const tbb::blocked_range<size_t>& range, Accum acc) {
        for (size_t i = range.begin() * stride; i < range.end() * stride && i < source.size();
             i += stride) {
          const Eigen::Vector3d q = R * source[i] + T.p;
          const int t = matches->Nearest(i, q, target);
          if (t < 0) continue;
          const PlaneTarget& pl = target.targets()[static_cast<size_t>(t)];
          const double r = pl.normal.dot(q - pl.mean);
          if (std::abs(r) > gate) continue;
          const double s = k2 / (k2 + r * r);
          double w = s * s;  // Geman-McClure
          if (s2 > 0.0) w *= s2 / (s2 + pl.thickness * pl.thickness);
          const Eigen::Vector3d nr = R.transpose() * pl.normal;
          Vector6d J;
          J << nr, source[i].cross(nr);
          acc.H.noalias() += w * J * J.transpose();
          acc.b.noalias() += w * r * J;
          acc.w_r2 += w * r * r;
          acc.w_sum += w;
          ++acc.n;
          if (std::abs(r) < tight) {
            acc.r2 += r * r;
            ++acc.n_tight;
          }
        }
        return acc;
      },
      [](Accum a, const Accum& b) {
        a.Join(b);
        return a;
      },
      tbb::simple_partitioner());
}

// Eigen-analysis of the Hessian over y = [dp, L dtheta] (E = diag(1, 1, 1, L, L, L), x = E^-1 y),
// normalised by the summed weights: H_y = E^-1 H E^-1 / w_sum, eigenvalues ascending.
struct Degeneracy {
  Vector6d e;  // diagonal of E
  Matrix6d V = Matrix6d::Identity();
  Vector6d lambda = Vector6d::Zero();
  int k = 0;  // the first k directions are degenerate
};

Degeneracy Analyse(const Matrix6d& H, double w_sum, double lever_arm, double threshold) {
  Degeneracy d;
  d.e << 1.0, 1.0, 1.0, lever_arm, lever_arm, lever_arm;
  const Vector6d inv = d.e.cwiseInverse();
  const Matrix6d Hy = inv.asDiagonal() * H * inv.asDiagonal() / std::max(w_sum, 1e-12);
  const Eigen::SelfAdjointEigenSolver<Matrix6d> es(Hy);
  d.V = es.eigenvectors();
  d.lambda = es.eigenvalues();
  while (threshold > 0.0 && d.k < 6 && !(d.lambda[d.k] >= threshold)) ++d.k;
  return d;
}

// Gauss-Newton step H dx = -b in the constrained directions only (the pseudo-inverse over the
// eigenvectors above the threshold: solution remapping).
Vector6d ConstrainedStep(const Degeneracy& d, const Vector6d& b, double w_sum) {
  const Vector6d g = -(d.e.cwiseInverse().asDiagonal() * b) / std::max(w_sum, 1e-12);
  Vector6d y = Vector6d::Zero();
  for (int i = d.k; i < 6; ++i) y += d.V.col(i) * (d.V.col(i).dot(g) / d.lambda[i]);
  return d.e.cwiseInverse().asDiagonal() * y;
}

// T with its components along the degenerate directions taken from the anchor A.
SE3 KeepAnchor(const SE3& T, const SE3& A, const Degeneracy& d) {
  Vector6d x;
  x << A.R().transpose() * (T.p - A.p), so3::LogQ(A.q.conjugate() * T.q);
  Vector6d y = d.e.asDiagonal() * x;
  for (int i = 0; i < d.k; ++i) y -= d.V.col(i) * d.V.col(i).dot(y);
  x = d.e.cwiseInverse().asDiagonal() * y;
  return SE3((A.q * so3::ExpQ(x.tail<3>())).normalized(), A.p + A.R() * x.head<3>());
}

double RmsRange(const std::vector<Eigen::Vector3d>& source) {
  double s = 0.0;
  for (const Eigen::Vector3d& p : source) s += p.squaredNorm();
  return std::max(1e-3, std::sqrt(s / static_cast<double>(source.size())));
}

}  // namespace

namespace {

// The robust kernel's annealing schedule of one registration.
struct Schedule {
  double gate = 0.0;        // correspondence gate [m]
  double kernel_min = 0.0;  // finest kernel scale
  double tight = 0.0;       // inlier distance counted as a tight correspondence
  double kernel = 0.0;      // current kernel scale
};

Schedule MakeSchedule(const RegistrationOptions& options) {
  Schedule s;
  s.gate = options.max_correspondence_distance;
  s.kernel_min = std::min(options.kernel_scale_min, s.gate / 3.0);
  s.kernel = options.kernel_scale_start > 0.0
                 ? std::clamp(options.kernel_scale_start, s.kernel_min, s.gate / 3.0)
                 : s.gate / 3.0;
  s.tight = 3.0 * s.kernel_min;
  return s;
}

// The last step taken, for the acceptance of a solve that ran out of iterations.
struct LastStep {
  double rot = 0.0;
  double trans = 0.0;
};

// Gauss-Newton iterations with kernel annealing; sets res->iterations and res->converged.
SE3 Iterate(const std::vector<Eigen::Vector3d>& source, const VoxelPlaneMap& target,
            const SE3& T_init, const RegistrationOptions& options, Schedule* sched, LastStep* last,
            MatchCache* matches, RegistrationResult* res) {
  const bool degeneracy_on = options.degeneracy_threshold > 0.0;
  SE3 T = T_init;
  size_t stride = 1;
  for (int it = 0; it < options.max_iterations; ++it) {
    const Accum a = Linearize(source, target, T, sched->gate, sched->kernel, options.point_noise,
                              sched->tight, matches, stride);
    res->iterations = it + 1;
    res->linearized_points += static_cast<long long>((source.size() + stride - 1) / stride);
    if (a.n < 6) break;
    Vector6d dx;
    const Degeneracy d = degeneracy_on
                             ? Analyse(a.H, a.w_sum, res->lever_arm, options.degeneracy_threshold)
                             : Degeneracy{};
    if (d.k == 6) break;  // nothing constrained
    if (options.rotation_only) {
      dx.setZero();
      dx.tail<3>() = a.H.bottomRightCorner<3, 3>().ldlt().solve(-a.b.tail<3>());
    } else {
      dx = d.k > 0 ? ConstrainedStep(d, a.b, a.w_sum) : Vector6d(a.H.ldlt().solve(-a.b));
    }
    if (!dx.allFinite()) break;
    T = SE3(T.q * so3::ExpQ(dx.tail<3>()), T.p + T.R() * dx.head<3>());
    last->rot = dx.tail<3>().norm();
    last->trans = dx.head<3>().norm();
    // Anneal the kernel once the step is small at the current scale; converge at the finest.
    const bool settled = dx.tail<3>().norm() < options.convergence_rotation &&
                         dx.head<3>().norm() < options.convergence_translation;
    const bool coarse_settled = dx.tail<3>().norm() < 1e-3 && dx.head<3>().norm() < 1e-2;
    if (sched->kernel > sched->kernel_min && (settled || coarse_settled)) {
      sched->kernel = std::max(sched->kernel_min, 0.5 * sched->kernel);
    } else if (settled && stride == 1) {
      res->converged = true;
      break;
    }
    // While the steps are large, about coarse_points of the points give the same direction at
    // a fraction of the cost; the steps that settle it use every point.
    stride = coarse_settled || options.coarse_points <= 0
                 ? 1
                 : std::max<size_t>(1, source.size() / static_cast<size_t>(options.coarse_points));
  }
  return T;
}

// The information of the solution: the Gauss-Newton Hessian over the residual variance, with no
// confidence where the geometry gives none (the degenerate eigen-components removed in the
// scaled frame of the analysis, mapped back).
void SetInformation(const Accum& a, const Degeneracy& d, RegistrationResult* res) {
  const double sigma2 = std::max(a.w_r2 / a.w_sum, 1e-8);
  Matrix6d H = a.H;
  if (d.k > 0) {
    Matrix6d Hy = Matrix6d::Zero();
    for (int i = d.k; i < 6; ++i) Hy += d.lambda[i] * d.V.col(i) * d.V.col(i).transpose();
    H = a.w_sum * d.e.asDiagonal() * Hy * d.e.asDiagonal();
  }
  res->information = H / sigma2;
  Eigen::SelfAdjointEigenSolver<Matrix6d> es(a.H);
  const double lmax = es.eigenvalues()[5];
  res->conditioning = lmax > 0.0 ? es.eigenvalues()[0] / lmax : 0.0;
}

}  // namespace

RegistrationResult RegisterPointToPlane(const std::vector<Eigen::Vector3d>& source,
                                        const VoxelPlaneMap& target, const SE3& T_init,
                                        const RegistrationOptions& options, const SE3* T_anchor) {
  RegistrationResult res;
  res.T_target_source = T_init;
  if (source.empty() || target.Empty()) return res;
  Schedule sched = MakeSchedule(options);
  res.lever_arm = RmsRange(source);
  LastStep last;
  MatchCache matches(source.size(), sched.gate + target.options().voxel_size);
  SE3 T = Iterate(source, target, T_init, options, &sched, &last, &matches, &res);
  // Final statistics at the solution; in degenerate directions the pose is the anchor's.
  Accum a = Linearize(source, target, T, sched.gate, sched.kernel, options.point_noise, sched.tight,
                      &matches);
  Degeneracy d;
  if (a.n > 6) {
    d = Analyse(a.H, a.w_sum, res.lever_arm, options.degeneracy_threshold);
    if (d.k > 0 && d.k < 6) {
      T = KeepAnchor(T, T_anchor ? *T_anchor : T_init, d);
      a = Linearize(source, target, T, sched.gate, sched.kernel, options.point_noise, sched.tight,
                    &matches);
    }
    res.min_scaled_eigenvalue = d.lambda[0];
    res.num_degenerate = d.k;
    res.degenerate_directions = d.V.leftCols(d.k);
  }
  res.T_target_source = T;
  res.num_inliers = a.n_tight;
  res.overlap = static_cast<double>(a.n_tight) / static_cast<double>(source.size());
  res.fitness = a.n_tight > 0 ? std::sqrt(a.r2 / a.n_tight) : 0.0;
  // Out of iterations while still creeping (GN hopping between two correspondence sets at the
  // millimetre level) is accepted; a large last step is not.
  const bool settled_enough = res.iterations > 0 && last.rot < 1e-3 && last.trans < 1e-2;
  if (a.n > 6 && a.w_sum > 0.0) SetInformation(a, d, &res);
  res.usable = (res.converged || settled_enough) && a.n_tight >= options.min_correspondences &&
               d.k < 6 && res.information.allFinite() && T.p.allFinite() &&
               T.q.coeffs().allFinite();
  return res;
}

Matrix6d DegenerateInformation(const RegistrationResult& result, double sigma_m) {
  Matrix6d info = Matrix6d::Zero();
  if (result.num_degenerate == 0 || !(sigma_m > 0.0)) return info;
  Vector6d e;
  e << 1.0, 1.0, 1.0, result.lever_arm, result.lever_arm, result.lever_arm;
  const auto& U = result.degenerate_directions;
  info = e.asDiagonal() * (U * U.transpose()) * e.asDiagonal() / (sigma_m * sigma_m);
  return info;
}

}  // namespace fusemap::frontend
