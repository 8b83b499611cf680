#include "fusemap/preintegration/imu_samples.h"

#include <algorithm>
#include <sstream>

#include "fusemap/core/conventions.h"
#include "fusemap/core/error.h"

namespace fusemap {

ImuSample InterpolateImu(const ImuSample& a, const ImuSample& b, int64_t t_ns) {
  const double s = static_cast<double>(t_ns - a.t_ns) / static_cast<double>(b.t_ns - a.t_ns);
  ImuSample out;
  out.t_ns = t_ns;
  out.acc = (1.0 - s) * a.acc + s * b.acc;
  out.gyro = (1.0 - s) * a.gyro + s * b.gyro;
  return out;
}

SampleSpan<ImuSample> ImuCovering(SampleSpan<ImuSample> samples, int64_t t_i_ns, int64_t t_j_ns) {
  if (t_j_ns <= t_i_ns) {
    std::ostringstream os;
    os << "IMU interval must have t_j > t_i, got t_i = " << t_i_ns << " ns, t_j = " << t_j_ns
       << " ns";
    throw Error(os.str());
  }
  if (samples.empty() || samples.front().t_ns > t_i_ns || samples.back().t_ns < t_j_ns) {
    std::ostringstream os;
    os << "IMU samples do not cover the interval [" << NsToSec(t_i_ns) << ", " << NsToSec(t_j_ns)
       << "] s";
    if (!samples.empty()) {
      os << " (samples span [" << NsToSec(samples.front().t_ns) << ", "
         << NsToSec(samples.back().t_ns) << "] s)";
    }
    throw Error(os.str());
  }
  const auto by_time = [](const ImuSample& s, int64_t t) { return s.t_ns < t; };
  // First sample at or after t_i (or the one before it), and the first at or after t_j.
  const ImuSample* first = std::lower_bound(samples.begin(), samples.end(), t_i_ns, by_time);
  const ImuSample* last = std::lower_bound(first, samples.end(), t_j_ns, by_time);
  if (first->t_ns != t_i_ns) --first;
  return {first, last + 1};
}

std::vector<ImuSample> SliceImu(SampleSpan<ImuSample> samples, int64_t t_i_ns, int64_t t_j_ns) {
  const SampleSpan<ImuSample> cover = ImuCovering(samples, t_i_ns, t_j_ns);
  // cover: [a sample at or before t_i, ..., the first sample at or after t_j].
  const ImuSample* first = cover.begin();
  const ImuSample* last = cover.end() - 1;
  std::vector<ImuSample> out;
  out.reserve(cover.size());
  if (first->t_ns == t_i_ns) {
    out.push_back(*first);
  } else {
    out.push_back(InterpolateImu(*first, *(first + 1), t_i_ns));
  }
  for (const ImuSample* it = first + 1; it != last; ++it) out.push_back(*it);
  if (last->t_ns == t_j_ns) {
    out.push_back(*last);
  } else {
    out.push_back(InterpolateImu(*(last - 1), *last, t_j_ns));
  }
  return out;
}

}  // namespace fusemap
