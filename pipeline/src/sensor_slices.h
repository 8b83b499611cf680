// The log's IMU samples and wheel speeds, cut to what one scan or one key frame needs. The
// front end cuts them once, when it reads the scan or makes the key frame; the back end gets its
// key frame's slices with the key frame and never reads the log's streams itself.
#pragma once

#include <algorithm>
#include <cstdint>
#include <string>
#include <vector>

#include "fusemap/core/sample_span.h"
#include "fusemap/core/types.h"
#include "fusemap/io/sensor_log.h"
#include "fusemap/preintegration/odometer_preintegration.h"

namespace fusemap::pipeline {

/// The samples of `stream` (sorted by t_ns) stamped within [t_from_ns, t_to_ns], as they are (no
/// interpolation): a view into `stream`, valid while it is neither destroyed nor resized.
template <class Sample>
SampleSpan<Sample> SamplesWithin(const std::vector<Sample>& stream, int64_t t_from_ns,
                                 int64_t t_to_ns) {
  const Sample* const begin = stream.data();
  const Sample* const end = begin + stream.size();
  const Sample* first = std::lower_bound(begin, end, t_from_ns,
                                         [](const Sample& s, int64_t t) { return s.t_ns < t; });
  const Sample* last =
      std::upper_bound(first, end, t_to_ns, [](int64_t t, const Sample& s) { return t < s.t_ns; });
  return {first, last};
}

/// The inertial and wheel data from the previous key frame (t_prev_ns) to this one (t_ns).
struct KeyFrameSlices {
  bool cut = false;  ///< false: nothing cut (the first key frame, or one made without the log)
  int64_t t_prev_ns = 0;
  int64_t t_ns = 0;
  /// ImuCovering over [t_prev_ns, t_ns]: the log's samples from the last at or before t_prev_ns
  /// to the first at or after t_ns, a view into SensorLog::imu (valid while the log is; no copy).
  /// Pre-integration interpolates the two ends and copies the samples once, into its own.
  /// Empty with imu_error when the log's IMU does not cover the span.
  SampleSpan<ImuSample> imu;
  std::string imu_error;
  /// SliceOdometer over the span (gyro of `imu`, encoder speed at each of its stamps); empty with
  /// odometer_error when the streams do not cover it.
  std::vector<OdometerSample> odometer;
  std::string odometer_error;
  /// The encoder speeds stamped within the span (standstill), a view into SensorLog::wheel.
  SampleSpan<WheelSpeed> wheel;
};

/// The key frame's slices of `log`: the IMU when `imu`, the wheel speeds when also `wheel`. The
/// IMU and wheel slices are views into `log`, which must outlive them.
KeyFrameSlices CutKeyFrameSlices(const SensorLog& log, bool imu, bool wheel, int64_t t_prev_ns,
                                 int64_t t_ns);

}  // namespace fusemap::pipeline
