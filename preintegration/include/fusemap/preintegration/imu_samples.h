// Checks on IMU sample streams and slicing them to key-frame intervals.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "fusemap/core/sample_span.h"
#include "fusemap/core/types.h"

namespace fusemap {

/// Linear interpolation of two samples at t_ns (a.t_ns <= t_ns <= b.t_ns, a.t_ns < b.t_ns).
ImuSample InterpolateImu(const ImuSample& a, const ImuSample& b, int64_t t_ns);

/// The samples covering [t_i_ns, t_j_ns], with the first and the last interpolated to exactly
/// t_i_ns and t_j_ns (not dropped, not snapped). `samples` must be strictly increasing in time.
/// Throws Error when the stream does not cover the interval or when t_j_ns <= t_i_ns.
std::vector<ImuSample> SliceImu(SampleSpan<ImuSample> samples, int64_t t_i_ns, int64_t t_j_ns);

/// The stretch of `samples` SliceImu reads for [t_i_ns, t_j_ns], as a view (no copy): from the
/// last sample at or before t_i_ns to the first at or after t_j_ns, so that SliceImu of it gives
/// the same samples as SliceImu of the whole stream. Throws the errors SliceImu throws.
SampleSpan<ImuSample> ImuCovering(SampleSpan<ImuSample> samples, int64_t t_i_ns, int64_t t_j_ns);

/// Largest gap between IMU samples accepted inside one pre-integration interval [s].
inline constexpr double kMaxImuGapSec = 0.1;

}  // namespace fusemap
