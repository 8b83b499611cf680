#include "sensor_slices.h"

#include "fusemap/core/error.h"
#include "fusemap/preintegration/imu_samples.h"

namespace fusemap::pipeline {

KeyFrameSlices CutKeyFrameSlices(const SensorLog& log, bool imu, bool wheel, int64_t t_prev_ns,
                                 int64_t t_ns) {
  KeyFrameSlices s;
  s.cut = true;
  s.t_prev_ns = t_prev_ns;
  s.t_ns = t_ns;
  if (!imu) return s;
  try {
    s.imu = ImuCovering(log.imu, t_prev_ns, t_ns);
  } catch (const Error& e) {
    s.imu_error = e.what();
  }
  if (!wheel) return s;
  if (!s.imu_error.empty()) {
    s.odometer_error = s.imu_error;  // SliceOdometer checks the IMU's coverage first
  } else {
    try {
      // `imu` covers the span as the whole log does, so slicing it gives the same samples.
      s.odometer = SliceOdometer(s.imu, log.wheel, t_prev_ns, t_ns);
    } catch (const Error& e) {
      s.odometer_error = e.what();
    }
  }
  s.wheel = SamplesWithin(log.wheel, t_prev_ns, t_ns);
  return s;
}

}  // namespace fusemap::pipeline
