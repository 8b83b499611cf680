#include "time_offset_stage.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "fusemap/core/conventions.h"
#include "fusemap/pipeline/scan_check.h"
#include "sensor_slices.h"

namespace fusemap::pipeline {

frontend::TimeOffsetEstimate EstimateTimeOffsetFromLog(const SensorLog& log, size_t n_scans,
                                                       frontend::OdometryOptions odometry) {
  // The gyro deskews the sweeps: a deskew with the last step's rate (constant velocity) bends
  // a sweep whose rate changed by that change, so its registered rotation lags the true one, and
  // the lag reads as a clock offset (14.7 ms on the simulated KITTI 00 route, whose lidar is on
  // the IMU clock). The gyro's rate over a sweep moves by the rate's change times the offset, a
  // second-order error in the sweep's bend. The prediction stays the constant-velocity one.
  odometry.use_imu = false;
  odometry.use_imu_for_deskew = odometry.deskew;
  odometry.estimate_gyro_bias = true;
  odometry.deskew_iterations = 0;
  odometry.place_by_prior = false;
  odometry.keep_keyframe_points = false;
  frontend::LidarOdometry lo(odometry, SE3());
  const SE3 T_l_b = odometry.T_b_l.Inverse();
  std::vector<frontend::StampedAttitude> attitudes;
  const size_t n = std::min(n_scans, log.scans.size());
  int64_t prev_ns = log.scans.empty() ? 0 : log.scans.front().t_ns;
  for (size_t i = 0; i < n; ++i) {
    const LidarScan scan = log.LoadScan(i);
    if (CheckScan(scan) != ScanFault::kNone) continue;
    // As the run's front end reads it: from the previous scan to the end of this sweep.
    const SampleSpan<ImuSample> imu =
        SamplesWithin(log.imu, std::min(prev_ns, scan.t_start_ns) - SecToNs(0.02),
                      std::max(scan.t_end_ns, scan.t_ns) + SecToNs(0.02));
    prev_ns = scan.t_ns;
    const frontend::OdometryStep step = lo.Process(scan, imu);
    if (step.status != frontend::ScanStatus::kTracked &&
        step.status != frontend::ScanStatus::kInitialized) {
      continue;
    }
    attitudes.push_back({step.t_ns, (step.T_w_l * T_l_b).q});
  }
  if (attitudes.size() < 2) {
    frontend::TimeOffsetEstimate e;
    e.reason = "fewer than 2 registered scans";
    return e;
  }
  return frontend::EstimateTimeOffset(attitudes, log.imu);
}

void ApplyLidarTimeOffset(const PipelineConfig& config, const frontend::OdometryOptions& odometry,
                          SensorLog* log, std::vector<std::string>* notes) {
  double offset_s = config.lidar.time_offset_s;
  if (config.lidar.estimate_time_offset && offset_s == 0.0) {
    if (log->imu.size() < 2) {
      notes->push_back("lidar time offset not estimated: the log has no IMU");
      return;
    }
    // Never beyond the scans the run itself reads (input.max_scans).
    size_t n = static_cast<size_t>(config.lidar.time_offset_scans);
    if (config.input.max_scans > 0) n = std::min(n, static_cast<size_t>(config.input.max_scans));
    const frontend::TimeOffsetEstimate e = EstimateTimeOffsetFromLog(*log, n, odometry);
    if (!e.solved) {
      notes->push_back("lidar time offset not estimated from the first " +
                       std::to_string(std::min(n, log->scans.size())) + " scans (" +
                       std::to_string(e.steps) + " registered steps): " + e.reason +
                       "; the stamps as the log has them");
      return;
    }
    char text[480];
    std::snprintf(text, sizeof(text),
                  "lidar time offset estimated from the first %zu scans' rotations against the "
                  "gyro: %+.2f ms +- %.2f ms (%d steps, %d left out, rotation residual %.3g "
                  "mrad rms, gyro bias %.2g %.2g %.2g mrad/s); %s%s",
                  std::min(n, log->scans.size()), e.raw_offset_s * 1e3, e.sigma_s * 1e3, e.steps,
                  e.outliers, e.residual_rad * 1e3, e.gyro_bias.x() * 1e3, e.gyro_bias.y() * 1e3,
                  e.gyro_bias.z() * 1e3,
                  e.significant ? "used as lidar.time_offset_s" : "not used: ", e.reason);
    notes->push_back(text);
    offset_s = e.offset_s;
  } else if (offset_s != 0.0) {
    char text[160];
    std::snprintf(text, sizeof(text),
                  "lidar stamps put on the IMU clock: each less lidar.time_offset_s = %+.2f ms",
                  offset_s * 1e3);
    notes->push_back(text);
  }
  ShiftLidarClock(log, SecToNs(offset_s));
}

}  // namespace fusemap::pipeline
