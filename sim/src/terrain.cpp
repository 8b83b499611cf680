#include "fusemap/sim/terrain.h"

#include <algorithm>
#include <cmath>
#include <random>

namespace fusemap::sim {

Terrain::Terrain(double amplitude_m, double wavelength_m, uint64_t seed) {
  std::mt19937_64 rng(seed ^ 0x7465727261696eULL);
  std::uniform_real_distribution<double> angle(-M_PI, M_PI);
  const double k = 2.0 * M_PI / wavelength_m;
  const double a1 = angle(rng), a2 = angle(rng);
  amp1_ = 0.6 * amplitude_m;
  amp2_ = 0.4 * amplitude_m;
  k1_ = k * Eigen::Vector2d(std::cos(a1), std::sin(a1));
  k2_ = 1.7 * k * Eigen::Vector2d(std::cos(a2), std::sin(a2));
  phase1_ = angle(rng);
  phase2_ = angle(rng);
  curvature_bound_ = amp1_ * k1_.squaredNorm() + amp2_ * k2_.squaredNorm();
}

Terrain Terrain::FromGrid(double x0, double y0, double res, int nx, int ny,
                          std::vector<double> heights) {
  Terrain t;
  t.gx0_ = x0;
  t.gy0_ = y0;
  t.gres_ = res;
  t.gnx_ = nx;
  t.gny_ = ny;
  t.grid_ = std::move(heights);
  // Bilinear patches: bound the curvature by the largest slope change between neighbours.
  double c = 0.0;
  for (int j = 0; j + 2 < ny; ++j) {
    for (int i = 0; i + 2 < nx; ++i) {
      const auto H = [&](int a, int b) { return t.grid_[static_cast<size_t>(b) * nx + a]; };
      c = std::max(c, std::abs(H(i + 2, j) - 2 * H(i + 1, j) + H(i, j)) / (res * res));
      c = std::max(c, std::abs(H(i, j + 2) - 2 * H(i, j + 1) + H(i, j)) / (res * res));
      c = std::max(c,
                   std::abs(H(i + 1, j + 1) - H(i + 1, j) - H(i, j + 1) + H(i, j)) / (res * res));
    }
  }
  t.curvature_bound_ = 2.0 * c + 1e-4;
  return t;
}

void Terrain::Anchor(double x, double y, double z) { offset_ += z - Height(x, y); }

double Terrain::Height(double x, double y) const {
  if (!grid_.empty()) {
    Eigen::Vector2d g;
    return Height(x, y, &g);
  }
  return amp1_ * std::sin(k1_.x() * x + k1_.y() * y + phase1_) +
         amp2_ * std::sin(k2_.x() * x + k2_.y() * y + phase2_) + offset_;
}

double Terrain::Height(double x, double y, Eigen::Vector2d* gradient) const {
  if (!grid_.empty()) {
    const double fx = std::clamp((x - gx0_) / gres_, 0.0, gnx_ - 1.000001);
    const double fy = std::clamp((y - gy0_) / gres_, 0.0, gny_ - 1.000001);
    const int i = static_cast<int>(fx), j = static_cast<int>(fy);
    const double u = fx - i, v = fy - j;
    const auto H = [&](int a, int b) { return grid_[static_cast<size_t>(b) * gnx_ + a]; };
    const double h00 = H(i, j), h10 = H(i + 1, j), h01 = H(i, j + 1), h11 = H(i + 1, j + 1);
    *gradient = Eigen::Vector2d(((1 - v) * (h10 - h00) + v * (h11 - h01)) / gres_,
                                ((1 - u) * (h01 - h00) + u * (h11 - h10)) / gres_);
    return (1 - u) * (1 - v) * h00 + u * (1 - v) * h10 + (1 - u) * v * h01 + u * v * h11 + offset_;
  }
  const double u1 = k1_.x() * x + k1_.y() * y + phase1_;
  const double u2 = k2_.x() * x + k2_.y() * y + phase2_;
  const double c1 = amp1_ * std::cos(u1), c2 = amp2_ * std::cos(u2);
  *gradient = c1 * k1_ + c2 * k2_;
  return amp1_ * std::sin(u1) + amp2_ * std::sin(u2) + offset_;
}

bool Terrain::Intersect(const Eigen::Vector3d& o, const Eigen::Vector3d& d, double t_max,
                        double* t_hit) const {
  Eigen::Vector2d g0;
  const double h0 = Height(o.x(), o.y(), &g0);
  return Intersect(o, d, t_max, h0, g0, t_hit);
}

bool Terrain::Intersect(const Eigen::Vector3d& o, const Eigen::Vector3d& d, double t_max, double h0,
                        const Eigen::Vector2d& g0, double* t_hit) const {
  // F(t) = height of the ray above the ground. With the curvature bound C, F is bracketed by
  // a + b t -/+ q t^2 (a = F(0), b = F'(0), q = C |d_xy|^2 / 2): no hit when the lower bound
  // stays positive up to t_max; else the root lies beyond the lower bound's first root.
  const double a = o.z() - h0;
  if (a <= 0.0) {
    *t_hit = 0.0;
    return true;
  }
  const double b = d.z() - g0.x() * d.x() - g0.y() * d.y();
  const double q = 0.5 * curvature_bound_ * (d.x() * d.x() + d.y() * d.y());
  if (a + t_max * (b - q * t_max) > 0.0) return false;
  double t = q > 1e-15 ? (b + std::sqrt(b * b + 4.0 * q * a)) / (2.0 * q) : -a / b;
  t = std::min(std::max(t, 0.0), t_max);
  const auto F = [&](double tt, double* dF) {
    Eigen::Vector2d g;
    const double h = Height(o.x() + tt * d.x(), o.y() + tt * d.y(), &g);
    *dF = d.z() - g.x() * d.x() - g.y() * d.y();
    return o.z() + tt * d.z() - h;
  };
  double lo = 0.0, hi = t_max;
  bool hi_checked = false;
  double f = 1.0;
  for (int it = 0; it < 40; ++it) {
    double dF;
    f = F(t, &dF);
    if (std::abs(f) < 1e-6) break;
    if (f > 0.0 && t >= t_max) return false;  // above the ground at t_max
    if (f > 0.0) {
      lo = t;
    } else {
      hi = t;
      hi_checked = true;
    }
    double next = dF != 0.0 ? t - f / dF : 0.5 * (lo + hi);
    if (next >= hi && !hi_checked) {
      double dh;
      if (F(hi, &dh) > 0.0) return false;  // still above the ground at t_max
      hi_checked = true;
    }
    if (!(next > lo && next < hi)) next = 0.5 * (lo + hi);
    t = next;
    if (hi - lo < 1e-7) break;
  }
  if (f > 1e-4) return false;
  *t_hit = t;
  return true;
}

}  // namespace fusemap::sim
