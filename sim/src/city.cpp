#include "fusemap/sim/city.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <random>
#include <set>
#include <sstream>

#include "fusemap/core/error.h"
#include "placement.h"
#include "traffic.h"

namespace fusemap::sim {
namespace {

using Eigen::Vector2d;
using Eigen::Vector2i;
using namespace detail;

// Random walk over the (n+1) x (n+1) grid nodes, no U-turns, until `length` is covered; retried
// until some street is driven twice.
std::vector<Vector2i> RandomRoute(const CityConfig& c, std::mt19937_64& rng, int* repeated) {
  const int n = c.grid_blocks;
  const Vector2i dirs[4] = {{1, 0}, {0, 1}, {-1, 0}, {0, -1}};
  for (int attempt = 0; attempt < 1000; ++attempt) {
    std::vector<Vector2i> nodes{{0, 0}};
    int dir = 0;
    double len = 0.0;
    while (len < c.length_m) {
      std::vector<int> options;
      for (int turn : {0, 1, 3}) {  // straight, left, right
        const int nd = (dir + turn) % 4;
        const Vector2i next = nodes.back() + dirs[nd];
        if (next.x() < 0 || next.y() < 0 || next.x() > n || next.y() > n) continue;
        options.push_back(nd);
        if (turn == 0) options.push_back(nd);  // straight on twice as likely
      }
      if (options.empty()) break;
      dir = options[std::uniform_int_distribution<size_t>(0, options.size() - 1)(rng)];
      nodes.push_back(nodes.back() + dirs[dir]);
      len += c.block_m;
    }
    std::map<std::pair<int, int>, int> count;
    for (size_t k = 0; k + 1 < nodes.size(); ++k) {
      const Vector2i a = nodes[k], b = nodes[k + 1];
      const Vector2i lo = a.cwiseMin(b);
      const int key = (a.x() == b.x()) ? 1 : 0;
      ++count[{lo.x() * 1000 + lo.y(), key}];
    }
    int rep = 0;
    for (const auto& kv : count) rep += kv.second > 1 ? 1 : 0;
    if (rep > 0 || c.length_m < 4.0 * c.block_m) {
      *repeated = rep;
      return nodes;
    }
  }
  throw Error("city route: no route with a repeated street found; enlarge city.length_m");
}

// Centre-line path through the nodes with rounded 90-degree corners, sampled every `ds` metres,
// offset to the right-hand lane. Returns points in city coordinates.
std::vector<Vector2d> LanePath(const std::vector<Vector2i>& nodes, const CityConfig& c, double ds) {
  std::vector<Vector2d> p;
  std::vector<Vector2d> tangent;
  const auto P = [&](size_t k) -> Vector2d {
    return Vector2d(nodes[k].x(), nodes[k].y()) * c.block_m;
  };
  const size_t m = nodes.size();
  const double r = c.corner_radius_m;
  const auto add_line = [&](const Vector2d& a, const Vector2d& b) {
    const double len = (b - a).norm();
    if (len <= 0.0) return;
    const Vector2d u = (b - a) / len;
    const int steps = std::max(1, static_cast<int>(std::ceil(len / ds)));
    for (int i = 0; i < steps; ++i) {
      p.push_back(a + u * (len * i / steps));
      tangent.push_back(u);
    }
  };
  Vector2d cursor = P(0);
  for (size_t k = 1; k < m; ++k) {
    const Vector2d u_in = (P(k) - P(k - 1)).normalized();
    if (k + 1 < m) {
      const Vector2d u_out = (P(k + 1) - P(k)).normalized();
      if (u_in.dot(u_out) > 0.5) continue;  // straight through
      const Vector2d a = P(k) - r * u_in;
      add_line(cursor, a);
      const Vector2d centre = a + r * u_out;
      const int steps = std::max(4, static_cast<int>(std::ceil(0.5 * M_PI * r / ds)));
      for (int i = 0; i < steps; ++i) {
        const double phi = 0.5 * M_PI * i / steps;
        p.push_back(centre + r * (-u_out * std::cos(phi) + u_in * std::sin(phi)));
        tangent.push_back((u_out * std::sin(phi) + u_in * std::cos(phi)).normalized());
      }
      cursor = P(k) + r * u_out;
    } else {
      add_line(cursor, P(k));
      p.push_back(P(k));
      tangent.push_back(u_in);
    }
  }
  for (size_t i = 0; i < p.size(); ++i) {
    p[i] += c.lane_offset_m * Vector2d(tangent[i].y(), -tangent[i].x());
  }
  return p;
}

// Gaussian smoothing of a polyline by index (uniform sampling), ends held.
std::vector<Vector2d> Smooth(const std::vector<Vector2d>& p, double sigma_samples) {
  const int w = static_cast<int>(std::ceil(3.0 * sigma_samples));
  std::vector<double> k(static_cast<size_t>(2 * w + 1));
  for (int i = -w; i <= w; ++i) {
    k[static_cast<size_t>(i + w)] = std::exp(-0.5 * i * i / (sigma_samples * sigma_samples));
  }
  const int n = static_cast<int>(p.size());
  std::vector<Vector2d> out(p.size());
  for (int i = 0; i < n; ++i) {
    Vector2d acc = Vector2d::Zero();
    double wsum = 0.0;
    for (int j = -w; j <= w; ++j) {
      const int idx = std::clamp(i + j, 0, n - 1);
      acc += k[static_cast<size_t>(j + w)] * p[static_cast<size_t>(idx)];
      wsum += k[static_cast<size_t>(j + w)];
    }
    out[static_cast<size_t>(i)] = acc / wsum;
  }
  return out;
}

// Resamples a polyline uniformly by arc length.
std::vector<Vector2d> Resample(const std::vector<Vector2d>& p, double ds) {
  std::vector<double> s(p.size(), 0.0);
  for (size_t i = 1; i < p.size(); ++i) s[i] = s[i - 1] + (p[i] - p[i - 1]).norm();
  std::vector<Vector2d> out;
  size_t j = 0;
  for (double q = 0.0; q <= s.back(); q += ds) {
    while (j + 2 < p.size() && s[j + 1] < q) ++j;
    const double seg = s[j + 1] - s[j];
    const double f = seg > 0.0 ? (q - s[j]) / seg : 0.0;
    out.push_back(p[j] + f * (p[j + 1] - p[j]));
  }
  return out;
}

constexpr double kDs = 0.5;     // path resampling step [m]
constexpr double kRate = 20.0;  // motion samples [Hz]

// Heading of each path point (central differences), unwrapped.
std::vector<double> PathHeadings(const std::vector<Vector2d>& path) {
  const size_t n = path.size();
  std::vector<double> heading(n);
  for (size_t i = 0; i < n; ++i) {
    const Vector2d d = path[std::min(i + 1, n - 1)] - path[i == 0 ? 0 : i - 1];
    heading[i] = std::atan2(d.y(), d.x());
    if (i > 0) {  // unwrap
      while (heading[i] - heading[i - 1] > M_PI) heading[i] -= 2.0 * M_PI;
      while (heading[i] - heading[i - 1] < -M_PI) heading[i] += 2.0 * M_PI;
    }
  }
  return heading;
}

// Speed profile over arc length (curvature limit, then acceleration limits both ways), as the
// time at each path point.
std::vector<double> TimesAlongPath(const std::vector<double>& heading, const CityConfig& c) {
  const size_t n = heading.size();
  std::vector<double> v(n);
  for (size_t i = 0; i < n; ++i) {
    const double kappa =
        std::abs(heading[std::min(i + 1, n - 1)] - heading[i == 0 ? 0 : i - 1]) / (2.0 * kDs);
    v[i] = std::min(c.max_speed_mps, std::sqrt(c.corner_lat_acc / std::max(kappa, 1e-9)));
  }
  v.front() = v.back() = 0.0;
  for (size_t i = 1; i < n; ++i)
    v[i] = std::min(v[i], std::sqrt(v[i - 1] * v[i - 1] + 2.0 * c.max_accel * kDs));
  for (size_t i = n - 1; i-- > 0;)
    v[i] = std::min(v[i], std::sqrt(v[i + 1] * v[i + 1] + 2.0 * c.max_decel * kDs));
  std::vector<double> t_of_s(n, 0.0);
  for (size_t i = 1; i < n; ++i) t_of_s[i] = t_of_s[i - 1] + 2.0 * kDs / (v[i - 1] + v[i]);
  return t_of_s;
}

// Gaussian smoothing in time (sigma 0.4 s, ends held) for gentle jerk.
std::vector<double> SmoothInTime(const std::vector<double>& s_t) {
  const size_t m = s_t.size();
  const double sig = 0.4 * kRate;
  const int w = static_cast<int>(std::ceil(3.0 * sig));
  std::vector<double> sm(m);
  for (size_t k = 0; k < m; ++k) {
    double acc = 0.0, ws = 0.0;
    for (int q = -w; q <= w; ++q) {
      const int idx = std::clamp(static_cast<int>(k) + q, 0, static_cast<int>(m) - 1);
      const double wt = std::exp(-0.5 * q * q / (sig * sig));
      acc += wt * s_t[static_cast<size_t>(idx)];
      ws += wt;
    }
    sm[k] = acc / ws;
  }
  return sm;
}

// s(t) at kRate with the stationary parts at both ends, smoothed in time.
std::vector<double> ArcLengthOverTime(const std::vector<double>& t_of_s, double route_length_m,
                                      const CityConfig& c) {
  const size_t n = t_of_s.size();
  const double t_drive = t_of_s.back();
  const double t_total = c.stationary_start_s + t_drive + c.stationary_end_s + 1.0;
  const size_t m = static_cast<size_t>(std::ceil(t_total * kRate)) + 1;
  std::vector<double> s_t(m);
  size_t j = 0;
  for (size_t k = 0; k < m; ++k) {
    const double t = static_cast<double>(k) / kRate - c.stationary_start_s;
    if (t <= 0.0) {
      s_t[k] = 0.0;
      continue;
    }
    if (t >= t_drive) {
      s_t[k] = route_length_m;
      continue;
    }
    while (j + 2 < n && t_of_s[j + 1] < t) ++j;
    const double f = (t - t_of_s[j]) / (t_of_s[j + 1] - t_of_s[j]);
    s_t[k] = kDs * (static_cast<double>(j) + f);
  }
  return SmoothInTime(s_t);
}

// The motion samples: position on the path at s(t), on the terrain at the IMU height, pitched and
// rolled with its slope.
std::vector<MotionSample> SamplesAlongPath(const std::vector<Vector2d>& path,
                                           const std::vector<double>& heading,
                                           const std::vector<double>& s_t, const Terrain& terrain,
                                           const CityConfig& c) {
  const size_t n = path.size();
  std::vector<MotionSample> samples;
  samples.reserve(s_t.size());
  for (size_t k = 0; k < s_t.size(); ++k) {
    const double x = s_t[k] / kDs;
    const size_t i = std::min(static_cast<size_t>(x), n - 2);
    const double f = x - static_cast<double>(i);
    MotionSample ms;
    ms.t = static_cast<double>(k) / kRate;
    const Vector2d q = path[i] + f * (path[i + 1] - path[i]);
    ms.yaw = heading[i] + f * (heading[i + 1] - heading[i]);
    Eigen::Vector2d g;
    const double h = terrain.Height(q.x(), q.y(), &g);
    const Vector2d fwd(std::cos(ms.yaw), std::sin(ms.yaw)), left(-fwd.y(), fwd.x());
    ms.p = {q.x(), q.y(), h + c.imu_height_m};
    ms.pitch = -std::atan(g.dot(fwd));
    ms.roll = std::atan(g.dot(left));
    samples.push_back(ms);
  }
  return samples;
}

// The world: blocks (one ring beyond the route's grid) lined with facades, streets with
// furniture; origin shifted like the path.
std::vector<Primitive> CityPrimitives(const SimConfig& config, const Vector2d& start,
                                      const Terrain& terrain) {
  const CityConfig& c = config.city;
  std::vector<Primitive> prims;
  const double B = c.block_m;
  const auto keep = [](const Vector2d&, double) { return true; };
  const int lo = -1, hi = c.grid_blocks + 1;
  const double max_depth = std::min(18.0, 0.5 * B - kBuildingSetbackMin - 1.0);
  for (int bi = lo; bi < hi; ++bi) {
    for (int bj = lo; bj < hi; ++bj) {
      std::mt19937_64 rng = Stream(config.seed, c.look_alike ? 100 : 1000 + bi * 97 + bj * 7919);
      const Vector2d corner = Vector2d(bi * B, bj * B) - start;
      // The four sides of the block, each seen from the street it faces (building on the left).
      const Vector2d o[4] = {corner, corner + Vector2d(B, 0), corner + Vector2d(B, B),
                             corner + Vector2d(0, B)};
      const Vector2d u[4] = {{1, 0}, {0, 1}, {-1, 0}, {0, -1}};
      for (int sd = 0; sd < 4; ++sd) {
        FacadeSide(o[sd], u[sd], kBuildingSetbackMin, B - kBuildingSetbackMin, +1, max_depth,
                   terrain, config.world, rng, &prims, keep);
      }
    }
  }
  for (int axis = 0; axis < 2; ++axis) {
    for (int a = lo; a <= hi; ++a) {
      for (int b = lo; b < hi; ++b) {
        std::mt19937_64 rng =
            Stream(config.seed, c.look_alike ? 200 : 50000 + axis * 100000 + a * 131 + b * 17);
        const Vector2d origin =
            (axis == 0 ? Vector2d(b * B, a * B) : Vector2d(a * B, b * B)) - start;
        const Vector2d u = axis == 0 ? Vector2d(1, 0) : Vector2d(0, 1);
        for (int side : {+1, -1}) {
          StreetSide(origin, u, kIntersectionClear, B - kIntersectionClear, side, terrain,
                     config.world, rng, &prims, keep);
        }
      }
    }
  }
  return prims;
}

}  // namespace

CityDrive BuildCityDrive(const SimConfig& config) {
  const CityConfig& c = config.city;
  CityDrive drive;
  std::mt19937_64 route_rng = Stream(config.seed, 1);
  drive.route = RandomRoute(c, route_rng, &drive.repeated_streets);

  // Lane path, smoothed (curvature continuous), resampled every 0.5 m; world origin at its start.
  std::vector<Vector2d> path = Resample(Smooth(LanePath(drive.route, c, 0.25), 12.0), kDs);
  const Vector2d start = path.front();
  for (Vector2d& q : path) q -= start;
  const size_t n = path.size();
  if (n < 10) throw Error("city route too short");
  const std::vector<double> heading = PathHeadings(path);
  drive.route_length_m = kDs * static_cast<double>(n - 1);
  const std::vector<double> s_t =
      ArcLengthOverTime(TimesAlongPath(heading, c), drive.route_length_m, c);

  Terrain terrain(c.terrain_amplitude_m, c.terrain_wavelength_m, config.seed);
  terrain.Anchor(0.0, 0.0, -c.imu_height_m);
  drive.samples = SamplesAlongPath(path, heading, s_t, terrain, c);
  drive.world = World(terrain, CityPrimitives(config, start, terrain));
  drive.world.SetTraffic(PlaceTraffic(config, start, drive.samples));
  return drive;
}

}  // namespace fusemap::sim
