// The log's IMU samples and wheel speeds, cut to what one scan or one key frame needs. The
// front end cuts them once, when it reads the scan or makes the key frame; the back end gets its
// key frame's slices with the key frame and never reads the log's streams itself.
#pragma once

#include <algorithm>
#include <cstdint>
#include <string>
#include <vector>

#include "fusemap/core/types.h"
#include "fusemap/io/sensor_log.h"
#include "fusemap/preintegration/odometer_preintegration.h"

namespace fusemap::pipeline {

/// The samples of `stream` (sorted by t_ns) stamped within [t_from_ns, t_to_ns], copied as they
/// are (no interpolation).
template <class Sample>
std::vector<Sample> SamplesWithin(const std::vector<Sample>& stream, int64_t t_from_ns,
                                  int64_t t_to_ns) {
  auto it = std::lower_bound(stream.begin(), stream.end(), t_from_ns,
                             [](const Sample& s, int64_t t) { return s.t_ns < t; });
  std::vector<Sample> out;
  for (; it != stream.end() && it->t_ns <= t_to_ns; ++it) out.push_back(*it);
  return out;
}

/// The inertial and wheel data from the previous key frame (t_prev_ns) to this one (t_ns).
struct KeyFrameSlices {
  bool cut = false;  ///< false: nothing cut (the first key frame, or one made without the log)
  int64_t t_prev_ns = 0;
  /// SliceImu over [t_prev_ns, t_ns]: the first and last sample interpolated to the two stamps,
  /// ready for pre-integration; empty with imu_error when the log's IMU does not cover the span.
  std::vector<ImuSample> imu;
  std::string imu_error;
  /// SliceOdometer over the span (gyro of `imu`, encoder speed at each of its stamps); empty with
  /// odometer_error when the streams do not cover it.
  std::vector<OdometerSample> odometer;
  std::string odometer_error;
  std::vector<WheelSpeed> wheel;  ///< the encoder speeds stamped within the span (standstill)
};

/// The key frame's slices of `log`: the IMU when `imu`, the wheel speeds when also `wheel`.
KeyFrameSlices CutKeyFrameSlices(const SensorLog& log, bool imu, bool wheel, int64_t t_prev_ns,
                                 int64_t t_ns);

}  // namespace fusemap::pipeline
