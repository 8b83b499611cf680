#include "fusemap/frontend/elevation.h"

#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <string>

#include "fusemap/core/error.h"
#include "fusemap/frontend/voxel_plane_map.h"

namespace fusemap::frontend {

ElevationShift::ElevationShift(double offset_deg) {
  if (offset_deg == 0.0) return;  // exactly the identity: points keep their bits
  const double a = offset_deg * M_PI / 180.0;
  cos_ = std::cos(a);
  sin_ = std::sin(a);
}

namespace {

void Check(const ElevationEstimateOptions& o) {
  auto positive = [](const char* field, double v) {
    if (!(v > 0.0)) throw ConfigError(field, "must be > 0, got " + std::to_string(v));
  };
  if (!(o.min_deg <= 0.0 && o.max_deg >= 0.0 && o.max_deg > o.min_deg)) {
    throw ConfigError("min_deg", "the interval [min_deg, max_deg] must contain 0 and not be empty");
  }
  positive("coarse_step_deg", o.coarse_step_deg);
  positive("fine_step_deg", o.fine_step_deg);
  positive("map_voxel", o.map_voxel);
  positive("point_voxel", o.point_voxel);
  if (o.keyframes < 2) throw ConfigError("keyframes", "must be >= 2");
  if (o.map_min_points < 3) throw ConfigError("map_min_points", "must be >= 3");
}

// Candidates keyed by their offset in micro-degrees, so that both passes share evaluations.
using Candidates = std::map<long long, ElevationCandidate>;

long long Key(double deg) { return std::llround(deg * 1e6); }

void Evaluate(const std::vector<double>& offsets, const std::vector<LidarScan>& scans,
              const OdometryOptions& odometry, const ElevationEstimateOptions& options,
              Candidates* out) {
  std::vector<double> todo;
  for (double d : offsets) {
    if (!out->count(Key(d))) todo.push_back(d);
  }
  std::vector<ElevationCandidate> got(todo.size());
  // Each candidate is its own odometry run: independent, so the order cannot change a result.
  tbb::parallel_for(size_t{0}, todo.size(), [&](size_t i) {
    got[i] = MeasureElevationOffset(scans, odometry, todo[i], options);
  });
  for (const ElevationCandidate& c : got) (*out)[Key(c.offset_deg)] = c;
}

// Offsets from lo to hi (both kept) in steps of `step`, on the grid through 0.
std::vector<double> Grid(double lo, double hi, double step) {
  std::vector<double> g;
  const long long first = static_cast<long long>(std::ceil(lo / step - 1e-9));
  const long long last = static_cast<long long>(std::floor(hi / step + 1e-9));
  for (long long k = first; k <= last; ++k) g.push_back(static_cast<double>(k) * step);
  return g;
}

// The counted candidate with the thinnest map (the first of equals); null when none counted.
const ElevationCandidate* Best(const Candidates& c) {
  const ElevationCandidate* best = nullptr;
  for (const auto& [key, e] : c) {
    if (e.keyframes < 2 || e.voxels == 0) continue;
    if (best == nullptr || e.thickness_m < best->thickness_m) best = &e;
  }
  return best;
}

// The thickness noise from the second differences of candidates `h` apart (the fine pass).
double FineNoise(const Candidates& c, double h) {
  double sum = 0.0;
  int n = 0;
  for (const auto& [key, e] : c) {
    const auto lo = c.find(Key(e.offset_deg - h)), hi = c.find(Key(e.offset_deg + h));
    if (lo == c.end() || hi == c.end()) continue;
    const double d = lo->second.thickness_m - 2.0 * e.thickness_m + hi->second.thickness_m;
    sum += d * d;
    ++n;
  }
  return n > 0 ? std::sqrt(sum / n / 6.0) : 0.0;
}

}  // namespace

ElevationCandidate MeasureElevationOffset(const std::vector<LidarScan>& scans,
                                          const OdometryOptions& odometry, double offset_deg,
                                          const ElevationEstimateOptions& options) {
  OdometryOptions oo = odometry;
  oo.elevation_offset_deg = offset_deg;
  oo.keep_keyframe_points = true;
  oo.keyframe_voxel = options.point_voxel;
  oo.use_imu = false;  // no samples are passed: the constant-velocity model
  oo.use_imu_for_deskew = false;
  LidarOdometry odo(oo);
  const size_t wanted = static_cast<size_t>(options.keyframes);
  for (const LidarScan& scan : scans) {
    if (odo.keyframes().size() >= wanted) break;
    odo.Process(scan);
  }
  VoxelPlaneMapOptions mo;
  mo.voxel_size = options.map_voxel;
  mo.min_points = options.map_min_points;
  mo.max_flatness = 1.0;  // every voxel with enough points counts, planar or not
  VoxelPlaneMap map(mo);
  ElevationCandidate c;
  c.offset_deg = offset_deg;
  std::vector<Eigen::Vector3d> pts;
  for (const KeyFrame& kf : odo.keyframes()) {
    if (c.keyframes >= options.keyframes) break;
    pts.clear();
    for (const CloudPoint& p : kf.points) pts.push_back(PositionOf(p));
    map.Add(map.Accumulate(pts, kf.T_w_l));
    ++c.keyframes;
  }
  map.Update();
  double sum = 0.0;
  for (const PlaneTarget& t : map.targets()) sum += t.thickness;
  c.voxels = map.targets().size();
  c.thickness_m = c.voxels > 0 ? sum / static_cast<double>(c.voxels) : 0.0;
  return c;
}

ElevationEstimate EstimateElevationOffset(const std::vector<LidarScan>& scans,
                                          const OdometryOptions& odometry,
                                          const ElevationEstimateOptions& options) {
  Check(options);
  ElevationEstimate e;
  e.scans = scans.size();
  Candidates c;
  Evaluate(Grid(options.min_deg, options.max_deg, options.coarse_step_deg), scans, odometry,
           options, &c);
  const ElevationCandidate* coarse = Best(c);
  if (coarse != nullptr) {
    const double lo = std::max(options.min_deg, coarse->offset_deg - options.coarse_step_deg);
    const double hi = std::min(options.max_deg, coarse->offset_deg + options.coarse_step_deg);
    Evaluate(Grid(lo, hi, options.fine_step_deg), scans, odometry, options, &c);
  }
  Evaluate({0.0}, scans, odometry, options, &c);
  for (const auto& [key, cand] : c) e.candidates.push_back(cand);
  e.thickness_at_zero_m = c.at(Key(0.0)).thickness_m;
  const ElevationCandidate* best = Best(c);
  if (best == nullptr) return e;
  e.best_deg = best->offset_deg;
  e.thickness_m = best->thickness_m;
  e.keyframes = best->keyframes;
  // A parabola through the best and its fine neighbours, its vertex kept between them.
  const double h = options.fine_step_deg;
  const auto lo = c.find(Key(best->offset_deg - h)), hi = c.find(Key(best->offset_deg + h));
  if (lo != c.end() && hi != c.end() && lo->second.voxels > 0 && hi->second.voxels > 0) {
    const double a = lo->second.thickness_m, b = best->thickness_m, d = hi->second.thickness_m;
    const double curv = a - 2.0 * b + d;
    if (curv > 0.0) e.best_deg += std::clamp(0.5 * h * (a - d) / curv, -h, h);
  }
  e.noise_m = FineNoise(c, h);
  e.significant = e.thickness_at_zero_m - e.thickness_m > 3.0 * e.noise_m && e.noise_m > 0.0;
  e.offset_deg = e.significant ? e.best_deg : 0.0;
  return e;
}

}  // namespace fusemap::frontend
