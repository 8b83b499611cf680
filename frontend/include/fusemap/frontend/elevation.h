// Elevation calibration of a spinning lidar: a whole-sensor offset of the beam elevations (a
// sensor whose beams fire higher than its nominal table reads a flat road as a shallow cone), the
// re-projection that corrects it, and its estimate from the data alone: the offset whose lidar
// odometry gives the thinnest map of the first key frames.
#pragma once

#include <Eigen/Core>
#include <cmath>
#include <cstddef>
#include <vector>

#include "fusemap/core/types.h"
#include "fusemap/frontend/odometry.h"

namespace fusemap::frontend {

/// Moves a point's elevation (its angle above the sensor's xy plane) by a fixed offset, keeping
/// its range and azimuth: a rotation by the offset in the vertical plane through the point.
class ElevationShift {
 public:
  explicit ElevationShift(double offset_deg);
  bool active() const { return sin_ != 0.0; }
  /// Points on the sensor's z axis (no azimuth) are left as they are.
  void Apply(Eigen::Vector3d* p) const {
    const double rho = std::hypot(p->x(), p->y());
    if (!(rho > 0.0)) return;
    const double rho_new = rho * cos_ - p->z() * sin_;
    const double z_new = rho * sin_ + p->z() * cos_;
    const double k = rho_new / rho;
    *p = Eigen::Vector3d(p->x() * k, p->y() * k, z_new);
  }

 private:
  double cos_ = 1.0, sin_ = 0.0;
};

struct ElevationEstimateOptions {
  double min_deg = -0.4;  ///< the searched interval of offsets [deg]
  double max_deg = 0.4;
  double coarse_step_deg = 0.1;  ///< first pass over the interval
  double fine_step_deg = 0.02;   ///< second pass, +- one coarse step about the best
  /// The map is built from the first this many key frames of each candidate's odometry.
  int keyframes = 40;
  double map_voxel = 0.5;     ///< voxels of the thickness measure [m]
  int map_min_points = 10;    ///< voxels with fewer points are not counted
  double point_voxel = 0.15;  ///< downsampling of each key frame's points for the map [m]
};

struct ElevationCandidate {
  double offset_deg = 0.0;
  double thickness_m = 0.0;  ///< mean plane thickness of the counted voxels
  size_t voxels = 0;         ///< counted voxels
  int keyframes = 0;         ///< key frames in the map
};

struct ElevationEstimate {
  /// The best candidate, refined by a parabola through it and its two fine neighbours (kept
  /// within them); 0 when fewer than two key frames came out of any candidate, or when the best
  /// is not significant.
  double offset_deg = 0.0;
  /// The best candidate's map is thinner than offset 0's by more than 3 noise_m; when not,
  /// offset_deg is 0 (the data do not tell an offset apart).
  bool significant = false;
  double best_deg = 0.0;  ///< the refined best candidate, significant or not
  /// Noise of the thickness figure: the RMS second difference of the fine pass / sqrt(6) (what
  /// independent noise of that size gives; a smooth curve adds little at fine steps).
  double noise_m = 0.0;
  double thickness_m = 0.0;                    ///< of the best candidate
  double thickness_at_zero_m = 0.0;            ///< of offset 0 (always evaluated)
  int keyframes = 0;                           ///< of the best candidate's map
  size_t scans = 0;                            ///< scans given
  std::vector<ElevationCandidate> candidates;  ///< every offset tried, in increasing offset
};

/// Mean plane thickness of the map of the first options.keyframes key frames that lidar
/// odometry (`odometry`, its elevation_offset_deg replaced by offset_deg) makes of `scans`.
ElevationCandidate MeasureElevationOffset(const std::vector<LidarScan>& scans,
                                          const OdometryOptions& odometry, double offset_deg,
                                          const ElevationEstimateOptions& options = {});

/// The offset in [min_deg, max_deg] whose odometry gives the thinnest map: a coarse pass, then a
/// fine one about its best. Uses the scans alone (no reference, no IMU). Throws ConfigError for
/// an empty interval or non-positive steps, counts or voxels.
ElevationEstimate EstimateElevationOffset(const std::vector<LidarScan>& scans,
                                          const OdometryOptions& odometry,
                                          const ElevationEstimateOptions& options = {});

}  // namespace fusemap::frontend
