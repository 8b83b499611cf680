// Object placement shared by the city and the route-following world builders (internal).
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <random>
#include <vector>

#include "fusemap/sim/sim_config.h"
#include "fusemap/sim/world.h"
#include "hash.h"

namespace fusemap::sim::detail {

using Eigen::Vector2d;

// Street cross-section, metres from the centre line.
constexpr double kParkedCarLateral = 4.5;
constexpr double kPoleLateral = 6.3;
constexpr double kTreeLateral = 7.6;
constexpr double kBuildingSetbackMin = 9.5;
constexpr double kIntersectionClear = 12.0;

inline std::mt19937_64 Stream(uint64_t seed, uint64_t tag) {
  std::seed_seq seq{static_cast<uint32_t>(seed), static_cast<uint32_t>(seed >> 32),
                    static_cast<uint32_t>(tag), static_cast<uint32_t>(tag >> 32)};
  return std::mt19937_64(seq);
}

inline double Uniform(std::mt19937_64& rng, double a, double b) {
  return std::uniform_real_distribution<double>(a, b)(rng);
}

inline void AddBox(std::vector<Primitive>* prims, Material m, float refl, const Vector2d& c,
                   double yaw, double half_along, double half_across, double z_lo, double z_hi) {
  Primitive b;
  b.kind = Primitive::Kind::kBox;
  b.material = m;
  b.reflectivity = refl;
  b.center = {c.x(), c.y(), 0.5 * (z_lo + z_hi)};
  b.half = {half_along, half_across, 0.5 * (z_hi - z_lo)};
  b.yaw = yaw;
  prims->push_back(b);
}

inline void AddCylinder(std::vector<Primitive>* prims, Material m, float refl, const Vector2d& c,
                        double radius, double z_lo, double height) {
  Primitive p;
  p.kind = Primitive::Kind::kCylinder;
  p.material = m;
  p.reflectivity = refl;
  p.center = {c.x(), c.y(), z_lo};
  p.radius = radius;
  p.height = height;
  prims->push_back(p);
}

inline void AddSphere(std::vector<Primitive>* prims, Material m, float refl,
                      const Eigen::Vector3d& c, double radius) {
  Primitive p;
  p.kind = Primitive::Kind::kSphere;
  p.material = m;
  p.reflectivity = refl;
  p.center = c;
  p.radius = radius;
  prims->push_back(p);
}

// Lowest and highest ground under a footprint (centre, heading, half sizes).
inline void GroundSpan(const Terrain& t, const Vector2d& c, double yaw, double ha, double hc,
                       double* lo, double* hi) {
  const Vector2d u(std::cos(yaw), std::sin(yaw)), l(-u.y(), u.x());
  *lo = 1e9;
  *hi = -1e9;
  for (double a : {-ha, 0.0, ha}) {
    for (double b : {-hc, 0.0, hc}) {
      const Vector2d q = c + a * u + b * l;
      const double h = t.Height(q.x(), q.y());
      *lo = std::min(*lo, h);
      *hi = std::max(*hi, h);
    }
  }
}

// Street furniture on one side of a street stretch: `origin` + s * u for s in [s0, s1], `side`
// +1 left of u, -1 right. `keep(p, clearance)` says whether a point is clear of the roadway.
template <typename Keep>
void StreetSide(const Vector2d& origin, const Vector2d& u, double s0, double s1, int side,
                const Terrain& terrain, const WorldConfig& wc, std::mt19937_64& rng,
                std::vector<Primitive>* prims, Keep&& keep) {
  const Vector2d l = side * Vector2d(-u.y(), u.x());
  const double yaw = std::atan2(u.y(), u.x());
  for (double s = s0 + Uniform(rng, 0.0, 3.0); s + 2.3 < s1; s += 6.5) {
    const bool car = Uniform(rng, 0.0, 1.0) < wc.parked_car_prob;
    const double jitter = Uniform(rng, -0.3, 0.3);
    const float refl = static_cast<float>(Uniform(rng, 0.5, 0.9));
    if (!car) continue;
    const Vector2d c = origin + (s + 2.25) * u + (kParkedCarLateral + jitter * 0.3) * l;
    if (!keep(c, 2.6)) continue;
    double lo, hi;
    GroundSpan(terrain, c, yaw, 2.25, 0.9, &lo, &hi);
    AddBox(prims, Material::kCar, refl, c, yaw, 2.25, 0.9, lo - 0.1, hi + 1.45);
  }
  for (double s = s0 + Uniform(rng, 0.0, wc.pole_spacing_m * 0.5); s < s1; s += wc.pole_spacing_m) {
    const Vector2d c = origin + s * u + kPoleLateral * l;
    if (!keep(c, 5.5)) continue;
    const double h = terrain.Height(c.x(), c.y());
    AddCylinder(prims, Material::kPole, 0.6f, c, 0.12, h - 0.3, Uniform(rng, 6.0, 8.5));
  }
  for (double s = s0 + Uniform(rng, 2.0, 8.0); s < s1; s += 12.0) {
    const bool tree = Uniform(rng, 0.0, 1.0) < wc.tree_prob;
    const double crown = Uniform(rng, 1.2, 2.0), trunk_h = Uniform(rng, 2.8, 4.0);
    const Vector2d c = origin + s * u + kTreeLateral * l;
    if (!tree) {
      // A bush instead, chosen by place so that the stream of the rest stays the same.
      if (HashPlace(c.x(), c.y(), 0x62757368u) >= wc.bush_prob || !keep(c, 6.0)) continue;
      const double h = terrain.Height(c.x(), c.y());
      const double r = 0.4 * crown;
      AddSphere(prims, Material::kCrown, 0.25f, {c.x(), c.y(), h + 0.6 * r}, r);
      continue;
    }
    if (!keep(c, 6.0)) continue;
    const double h = terrain.Height(c.x(), c.y());
    AddCylinder(prims, Material::kTrunk, 0.3f, c, 0.22, h - 0.3, trunk_h + 0.5);
    AddSphere(prims, Material::kCrown, 0.2f, {c.x(), c.y(), h + trunk_h + crown * 0.8}, crown);
  }
}

// Facades along one side of a stretch: boxes of random width, depth, height and setback.
template <typename Keep>
void FacadeSide(const Vector2d& origin, const Vector2d& u, double s0, double s1, int side,
                double max_depth, const Terrain& terrain, const WorldConfig& wc,
                std::mt19937_64& rng, std::vector<Primitive>* prims, Keep&& keep) {
  const Vector2d l = side * Vector2d(-u.y(), u.x());
  const double yaw = std::atan2(u.y(), u.x());
  double s = s0 + Uniform(rng, 0.0, 4.0);
  while (s < s1 - 6.0) {
    double w = Uniform(rng, 10.0, 28.0);
    w = std::min(w, s1 - s);
    const double depth = Uniform(rng, 8.0, std::max(8.5, max_depth));
    const double setback = Uniform(rng, kBuildingSetbackMin, kBuildingSetbackMin + 2.5);
    const double height = Uniform(rng, wc.building_height_min_m, wc.building_height_max_m);
    const float refl = static_cast<float>(Uniform(rng, 0.25, 0.6));
    const double gap =
        Uniform(rng, 0.0, 1.0) < 0.25 ? Uniform(rng, 8.0, 20.0) : Uniform(rng, 0.0, 4.0);
    const Vector2d c = origin + (s + 0.5 * w) * u + (setback + 0.5 * depth) * l;
    bool clear = true;
    for (double a : {-0.5, 0.0, 0.5}) {
      for (double b : {-0.5, 0.5}) {
        clear = clear && keep(c + a * w * u + b * depth * l, kBuildingSetbackMin - 0.5);
      }
    }
    if (clear && w >= 6.0) {
      double lo, hi;
      GroundSpan(terrain, c, yaw, 0.5 * w, 0.5 * depth, &lo, &hi);
      AddBox(prims, Material::kBuilding, refl, c, yaw, 0.5 * w, 0.5 * depth, lo - 0.5, hi + height);
    }
    s += w + gap;
  }
}

}  // namespace fusemap::sim::detail
