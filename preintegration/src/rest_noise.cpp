#include "fusemap/preintegration/rest_noise.h"

#include <algorithm>
#include <cmath>

#include "fusemap/core/conventions.h"

namespace fusemap {
namespace {

using Eigen::Vector3d;

struct Span {
  int64_t a = 0, b = 0;
};

// The longest run of consecutive wheel speeds at rest, from its first to its last stamp.
Span LongestRest(const std::vector<WheelSpeed>& wheel, double rest_speed) {
  Span best;
  size_t i = 0;
  while (i < wheel.size()) {
    if (!(std::abs(wheel[i].speed) <= rest_speed)) {
      ++i;
      continue;
    }
    size_t j = i;
    while (j + 1 < wheel.size() && std::abs(wheel[j + 1].speed) <= rest_speed) ++j;
    if (wheel[j].t_ns - wheel[i].t_ns > best.b - best.a) best = {wheel[i].t_ns, wheel[j].t_ns};
    i = j + 1;
  }
  return best;
}

}  // namespace

RestNoise EstimateRestNoise(const std::vector<ImuSample>& imu, const std::vector<WheelSpeed>& wheel,
                            const RestNoiseOptions& options) {
  RestNoise out;
  const Span rest = LongestRest(wheel, options.rest_speed_mps);
  const int64_t a = rest.a + SecToNs(options.trim_s), b = rest.b - SecToNs(options.trim_s);
  if (b - a < SecToNs(options.min_rest_s)) return out;
  auto first = std::lower_bound(imu.begin(), imu.end(), a,
                                [](const ImuSample& s, int64_t t) { return s.t_ns < t; });
  auto last = std::upper_bound(first, imu.end(), b,
                               [](int64_t t, const ImuSample& s) { return t < s.t_ns; });
  const size_t n = static_cast<size_t>(last - first);
  if (n < std::max<size_t>(options.min_samples, 2)) return out;
  Vector3d mg = Vector3d::Zero(), ma = Vector3d::Zero();
  for (auto it = first; it != last; ++it) {
    mg += it->gyro;
    ma += it->acc;
  }
  mg /= static_cast<double>(n);
  ma /= static_cast<double>(n);
  Vector3d vg = Vector3d::Zero(), va = Vector3d::Zero();
  for (auto it = first; it != last; ++it) {
    vg += (it->gyro - mg).cwiseAbs2();
    va += (it->acc - ma).cwiseAbs2();
  }
  const double dt = NsToSec((last - 1)->t_ns - first->t_ns) / static_cast<double>(n - 1);
  vg /= static_cast<double>(n - 1);
  va /= static_cast<double>(n - 1);
  out.t_start_ns = first->t_ns;
  out.t_end_ns = (last - 1)->t_ns;
  out.samples = n;
  out.gyro_white = (vg * dt).cwiseSqrt();
  out.acc_white = (va * dt).cwiseSqrt();
  out.gyro_mean = mg;
  out.acc_mean = ma;
  out.found = out.gyro_white.allFinite() && out.acc_white.allFinite() &&
              out.gyro_white.minCoeff() > 0.0 && out.acc_white.minCoeff() > 0.0;
  return out;
}

}  // namespace fusemap
