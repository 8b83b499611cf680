// Lidar-only odometry on a simulated city drive (64-beam lidar, per-point firing times, motion
// distortion in every sweep): drift well under 1 %, and measurably larger with deskew off (the
// same sweeps fed to both). The 1 km figures are in frontend_bench --sim.
#include <gtest/gtest.h>

#include <cstdio>

#include "fusemap/frontend/odometry.h"
#include "fusemap/sim/simulate.h"

namespace fusemap::frontend {
namespace {

TEST(SimOdometry, DriftSmallAndDeskewMatters) {
  sim::SimConfig config;
  config.city.length_m = 150.0;
  config.city.stationary_start_s = 0.5;
  config.city.stationary_end_s = 0.0;
  const sim::SimResult r = sim::SimulateDrive(config);
  OdometryOptions off;
  off.deskew = false;
  LidarOdometry on_odo{OdometryOptions{}}, off_odo{off};
  SE3 g0;
  Eigen::Vector3d last = Eigen::Vector3d::Zero();
  double dist = 0.0, sq_on = 0.0, sq_off = 0.0, err_on = 0.0, err_off = 0.0;
  for (size_t k = 0; k < r.sweeps.size(); ++k) {
    const sim::SimulatedScan sw = r.Sweep(k);
    ASSERT_TRUE(sw.scan.has_point_times);
    const OdometryStep a = on_odo.Process(sw.scan);
    const OdometryStep b = off_odo.Process(sw.scan);
    const SE3 g_w = r.trajectory->Pose(r.TrajTime(sw.scan.t_ns)) * r.T_b_l;
    if (k == 0) {
      g0 = g_w;
      last = g_w.p;
    }
    dist += (g_w.p - last).norm();
    last = g_w.p;
    const SE3 g = g0.Inverse() * g_w;
    err_on = (g.p - a.T_w_l.p).norm();
    err_off = (g.p - b.T_w_l.p).norm();
    sq_on += err_on * err_on;
    sq_off += err_off * err_off;
  }
  const double n = static_cast<double>(r.sweeps.size());
  const double rms_on = std::sqrt(sq_on / n), rms_off = std::sqrt(sq_off / n);
  std::printf(
      "sim %.0f m: deskew on final %.3f m (%.3f %%) RMS %.3f m; off final %.3f m RMS %.3f m\n",
      dist, err_on, 100.0 * err_on / dist, rms_on, err_off, rms_off);
  EXPECT_GT(dist, 100.0);
  EXPECT_EQ(on_odo.warnings().total(), 0);
  EXPECT_LT(err_on, 0.01 * dist);
  EXPECT_GT(rms_off, 2.0 * rms_on);
}

}  // namespace
}  // namespace fusemap::frontend
