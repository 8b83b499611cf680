// The lidar elevation offset: the re-projection moves a point's elevation by exactly the offset
// and keeps its range and azimuth; the odometry applies it to the points it registers; and the
// estimate from the data finds the offset a simulated lidar fires at.
#include "fusemap/frontend/elevation.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include "fusemap/core/error.h"
#include "fusemap/sim/simulate.h"

namespace fusemap::frontend {
namespace {

constexpr double kDeg = M_PI / 180.0;

Eigen::Vector3d Polar(double range, double azimuth_deg, double elevation_deg) {
  const double a = azimuth_deg * kDeg, e = elevation_deg * kDeg;
  return range * Eigen::Vector3d(std::cos(e) * std::cos(a), std::cos(e) * std::sin(a), std::sin(e));
}

TEST(ElevationShift, MovesTheElevationAndKeepsRangeAndAzimuth) {
  for (double az : {-170.0, -30.0, 0.0, 45.0, 120.0}) {
    for (double el : {-24.9, -8.0, 0.0, 2.0}) {
      for (double off : {-0.4, 0.22, 1.5}) {
        Eigen::Vector3d p = Polar(23.5, az, el);
        ElevationShift(off).Apply(&p);
        const Eigen::Vector3d want = Polar(23.5, az, el + off);
        EXPECT_NEAR((p - want).norm(), 0.0, 1e-12) << az << " " << el << " " << off;
        EXPECT_NEAR(p.norm(), 23.5, 1e-12);
        EXPECT_NEAR(std::atan2(p.y(), p.x()), az * kDeg, 1e-12);
        EXPECT_NEAR(std::asin(p.z() / p.norm()) / kDeg, el + off, 1e-10);
      }
    }
  }
}

TEST(ElevationShift, ZeroIsTheIdentityAndTheAxisStays) {
  EXPECT_FALSE(ElevationShift(0.0).active());
  Eigen::Vector3d axis(0.0, 0.0, -3.0);
  ElevationShift(0.3).Apply(&axis);
  EXPECT_EQ(axis, Eigen::Vector3d(0.0, 0.0, -3.0));
}

TEST(ElevationShift, TheOdometryRegistersShiftedPoints) {
  // One scan of points on a ring at elevation -10 deg: the first key frame keeps them (lidar
  // frame), raised by the offset.
  LidarScan scan;
  for (int i = 0; i < 3600; ++i) {
    const Eigen::Vector3d p = Polar(10.0 + 0.01 * (i % 7), 0.1 * i, -10.0 + 0.5 * (i % 5));
    scan.points.push_back({static_cast<float>(p.x()), static_cast<float>(p.y()),
                           static_cast<float>(p.z()), 1.f, 0.f, 0});
  }
  OdometryOptions o;
  o.elevation_offset_deg = 0.5;
  o.keyframe_voxel = 0.01;
  o.min_points = 10;
  LidarOdometry odo(o);
  odo.Process(scan);
  ASSERT_EQ(odo.keyframes().size(), 1u);
  double most = 0.0;
  for (const CloudPoint& p : odo.keyframes()[0].points) {
    const Eigen::Vector3d q = PositionOf(p);
    const double el = std::asin(q.z() / q.norm()) / kDeg + 10.0;  // in {0, 0.5, ..} + 0.5
    const double off = el - 0.5 * std::round((el - 0.5) / 0.5);
    most = std::max(most, std::abs(off - 0.5));
  }
  EXPECT_LT(most, 1e-4);  // float storage
  o.elevation_offset_deg = 11.0;
  EXPECT_THROW(LidarOdometry{o}, ConfigError);
}

// A short plain city drive whose 32 beams fire `bias_deg` above their nominal table.
std::vector<LidarScan> ShortDrive(double bias_deg) {
  sim::SimConfig config;
  config.seed = 3;
  config.city.length_m = 60.0;
  config.city.stationary_start_s = 0.2;
  config.city.stationary_end_s = 0.0;
  config.lidar.beams = 32;
  config.lidar.azimuth_res_deg = 1.0;
  config.lidar.elevation_bias_deg = bias_deg;
  const sim::SimResult r = sim::SimulateDrive(config);
  std::vector<LidarScan> scans;
  for (size_t k = 0; k < r.sweeps.size(); ++k) scans.push_back(r.Sweep(k).scan);
  return scans;
}

TEST(ElevationEstimate, RecoversTheOffsetOfASimulatedLidar) {
  // The estimate uses the scans alone.
  constexpr double kTrue = 0.22, kTolerance = 0.03;
  const std::vector<LidarScan> scans = ShortDrive(kTrue);
  ElevationEstimateOptions eo;
  eo.keyframes = 20;
  const ElevationEstimate e = EstimateElevationOffset(scans, OdometryOptions{}, eo);
  std::printf(
      "%zu scans: estimate %.3f deg (true %.2f), thickness %.5f m (%.5f m at 0, noise "
      "%.5f m), %zu offsets\n",
      scans.size(), e.offset_deg, kTrue, e.thickness_m, e.thickness_at_zero_m, e.noise_m,
      e.candidates.size());
  for (const ElevationCandidate& c : e.candidates) {
    std::printf("  %+.2f deg: %.5f m over %zu voxels, %d key frames\n", c.offset_deg, c.thickness_m,
                c.voxels, c.keyframes);
  }
  EXPECT_TRUE(e.significant) << e.noise_m;
  EXPECT_NEAR(e.offset_deg, kTrue, kTolerance);
  EXPECT_LT(e.thickness_m, e.thickness_at_zero_m);
}

TEST(ElevationEstimate, KeepsZeroForALidarWithoutOffset) {
  // The same drive without an elevation error: whatever candidate is thinnest, it is not 3
  // noise below offset 0, so the estimate stays at 0.
  ElevationEstimateOptions eo;
  eo.keyframes = 20;
  const ElevationEstimate e = EstimateElevationOffset(ShortDrive(0.0), OdometryOptions{}, eo);
  std::printf("best %.3f deg, thickness %.5f m (%.5f m at 0, noise %.5f m)\n", e.best_deg,
              e.thickness_m, e.thickness_at_zero_m, e.noise_m);
  EXPECT_FALSE(e.significant);
  EXPECT_EQ(e.offset_deg, 0.0);
}

TEST(ElevationEstimate, RefusesAnEmptyInterval) {
  ElevationEstimateOptions eo;
  eo.min_deg = 0.1;
  EXPECT_THROW(EstimateElevationOffset({}, OdometryOptions{}, eo), ConfigError);
  eo = {};
  eo.fine_step_deg = 0.0;
  EXPECT_THROW(EstimateElevationOffset({}, OdometryOptions{}, eo), ConfigError);
}

}  // namespace
}  // namespace fusemap::frontend
