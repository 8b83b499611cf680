#include "fusemap/sim/route_world.h"

#include <cmath>
#include <unordered_map>

#include "fusemap/core/error.h"
#include "placement.h"

namespace fusemap::sim {
namespace {

using Eigen::Vector2d;
using namespace detail;

// Points on a 2-D hash grid for "nearest within r" queries.
class PointHash {
 public:
  explicit PointHash(double cell) : cell_(cell) {}
  void Add(const Vector2d& p, double value) { map_[Key(p)].push_back({p, value}); }
  /// Smallest distance to a stored point, searching cells within `r` (inf when none).
  double Nearest(const Vector2d& p, double r, double* value = nullptr) const {
    double best = std::numeric_limits<double>::infinity();
    const int k = static_cast<int>(std::ceil(r / cell_));
    const auto [cx, cy] = Cell(p);
    for (int dx = -k; dx <= k; ++dx) {
      for (int dy = -k; dy <= k; ++dy) {
        auto it = map_.find(Pack(cx + dx, cy + dy));
        if (it == map_.end()) continue;
        for (const auto& e : it->second) {
          const double d = (e.first - p).norm();
          if (d < best) {
            best = d;
            if (value) *value = e.second;
          }
        }
      }
    }
    return best;
  }
  template <typename Fn>
  void ForNear(const Vector2d& p, double r, Fn&& fn) const {
    const int k = static_cast<int>(std::ceil(r / cell_));
    const auto [cx, cy] = Cell(p);
    for (int dx = -k; dx <= k; ++dx) {
      for (int dy = -k; dy <= k; ++dy) {
        auto it = map_.find(Pack(cx + dx, cy + dy));
        if (it == map_.end()) continue;
        for (const auto& e : it->second) fn(e.first, e.second);
      }
    }
  }

 private:
  std::pair<int, int> Cell(const Vector2d& p) const {
    return {static_cast<int>(std::floor(p.x() / cell_)),
            static_cast<int>(std::floor(p.y() / cell_))};
  }
  // The two cells' 32-bit patterns side by side, shifted as unsigned: a left shift of a
  // negative signed value is undefined before C++20 (UBSan flags it).
  static int64_t Pack(int x, int y) {
    const uint64_t hi = static_cast<uint64_t>(static_cast<uint32_t>(x)) << 32;
    return static_cast<int64_t>(hi | static_cast<uint32_t>(y));
  }
  int64_t Key(const Vector2d& p) const {
    const auto [x, y] = Cell(p);
    return Pack(x, y);
  }
  double cell_;
  std::unordered_map<int64_t, std::vector<std::pair<Vector2d, double>>> map_;
};

// Height field: Gaussian-weighted route ground heights, the nearest one far from the route.
Terrain TerrainAlongRoute(const std::vector<Vector2d>& pts, const std::vector<double>& ground,
                          const PointHash& road) {
  constexpr double kRes = 4.0, kMargin = 120.0, kSigma = 8.0;
  Vector2d lo = pts.front(), hi = pts.front();
  for (const Vector2d& p : pts) {
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
  lo -= Vector2d::Constant(kMargin);
  hi += Vector2d::Constant(kMargin);
  const int nx = static_cast<int>(std::ceil((hi.x() - lo.x()) / kRes)) + 1;
  const int ny = static_cast<int>(std::ceil((hi.y() - lo.y()) / kRes)) + 1;
  std::vector<double> h(static_cast<size_t>(nx) * ny);
  std::vector<size_t> coarse;
  for (size_t i = 0; i < pts.size(); i += 10) coarse.push_back(i);
  for (int j = 0; j < ny; ++j) {
    for (int i = 0; i < nx; ++i) {
      const Vector2d c = lo + kRes * Vector2d(i, j);
      double ws = 0.0, acc = 0.0;
      road.ForNear(c, 3.0 * kSigma, [&](const Vector2d& p, double z) {
        const double w = std::exp(-0.5 * (p - c).squaredNorm() / (kSigma * kSigma));
        ws += w;
        acc += w * z;
      });
      double z = 0.0;
      if (ws > 1e-6) {
        z = acc / ws;
      } else {
        double best = std::numeric_limits<double>::infinity();
        for (size_t k : coarse) {
          const double d = (pts[k] - c).squaredNorm();
          if (d < best) best = d, z = ground[k];
        }
      }
      h[static_cast<size_t>(j) * nx + i] = z;
    }
  }
  return Terrain::FromGrid(lo.x(), lo.y(), kRes, nx, ny, std::move(h));
}

}  // namespace

World BuildWorldAlongRoute(const std::vector<MotionSample>& route, const SimConfig& config) {
  const double imu_h = config.city.imu_height_m;
  // The route every ~1 m, with its ground height.
  std::vector<Vector2d> pts;
  std::vector<double> ground;
  for (const MotionSample& s : route) {
    const Vector2d q = s.p.head<2>();
    if (pts.empty() || (q - pts.back()).norm() >= 1.0) {
      pts.push_back(q);
      ground.push_back(s.p.z() - imu_h);
    }
  }
  if (pts.size() < 2) throw Error("the given trajectory does not move (under 1 m)");
  PointHash road(8.0);
  for (size_t i = 0; i < pts.size(); ++i) road.Add(pts[i], ground[i]);
  Terrain terrain = TerrainAlongRoute(pts, ground, road);

  // Objects along straight-ish 30 m stretches, kept clear of the route and of each other.
  std::vector<Primitive> prims;
  PointHash placed(4.0);
  const auto keep = [&](const Vector2d& p, double clearance) {
    if (road.Nearest(p, clearance) < clearance) return false;
    if (clearance >= kBuildingSetbackMin - 0.5) return true;  // facades may touch each other
    if (placed.Nearest(p, 1.5) < 1.5) return false;           // furniture of a street driven twice
    placed.Add(p, 0.0);
    return true;
  };
  std::mt19937_64 rng = Stream(config.seed, 300);
  constexpr double kStretch = 30.0;
  size_t i = 0;
  while (i + 1 < pts.size()) {
    size_t j = i;
    while (j + 1 < pts.size() && (pts[j] - pts[i]).norm() < kStretch) ++j;
    const Vector2d d = pts[j] - pts[i];
    const double len = d.norm();
    if (len < 0.8 * kStretch) break;
    const Vector2d u = d / len;
    bool straight = true;
    for (size_t k = i; k <= j; ++k) {
      const Vector2d r = pts[k] - pts[i];
      straight = straight && std::abs(u.x() * r.y() - u.y() * r.x()) < 1.0;
    }
    if (straight) {
      for (int side : {+1, -1}) {
        StreetSide(pts[i], u, 0.0, len, side, terrain, config.world, rng, &prims, keep);
        FacadeSide(pts[i], u, 0.0, len, side, 14.0, terrain, config.world, rng, &prims, keep);
      }
    }
    i = j;
  }
  return World(std::move(terrain), std::move(prims));
}

}  // namespace fusemap::sim
