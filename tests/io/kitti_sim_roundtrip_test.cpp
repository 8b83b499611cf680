// A simulated drive written in KITTI raw layout and read back by ReadKittiRaw: every stream, the
// ground truth, the extrinsics and the scans come back as simulated, and the OXTS attitude
// convention of the writer and the reader agree.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include "fusemap/core/so3.h"
#include "fusemap/io/kitti_raw.h"
#include "fusemap/sim/kitti_writer.h"
#include "fusemap/sim/simulate.h"
#include "kitti_test_util.h"

namespace fusemap {
namespace {

sim::SimConfig SmallDrive() {
  sim::SimConfig c;
  c.seed = 11;
  c.city.length_m = 150.0;
  c.city.block_m = 60.0;
  c.city.grid_blocks = 2;
  c.city.stationary_start_s = 1.0;
  c.city.stationary_end_s = 0.5;
  c.lidar.beams = 16;
  c.lidar.azimuth_res_deg = 2.0;
  c.gnss.p_b_a = Eigen::Vector3d(0.2, -0.1, 1.1);
  return c;
}

struct RoundTrip {
  sim::SimResult sim;
  sim::WriteSummary written;
  SensorLog log;
};

const RoundTrip& Shared() {
  static const RoundTrip rt = [] {
    RoundTrip r;
    r.sim = sim::SimulateDrive(SmallDrive());
    r.written = sim::WriteKittiRaw(r.sim, test::ScratchDir("roundtrip").string());
    r.log = ReadKittiRaw(r.written.drive_dir);
    return r;
  }();
  return rt;
}

TEST(KittiSimRoundTrip, ImuWheelAndGnss) {
  const RoundTrip& rt = Shared();
  const SensorLog& log = rt.log;
  ASSERT_EQ(log.imu.size(), rt.sim.imu.size());
  ASSERT_EQ(log.wheel.size(), rt.sim.wheel.size());
  for (size_t k = 0; k < log.imu.size(); ++k) {
    ASSERT_EQ(log.imu[k].t_ns, rt.sim.imu[k].t_ns) << k;
    ASSERT_LT((log.imu[k].acc - rt.sim.imu[k].acc).norm(), 1e-12) << k;
    ASSERT_LT((log.imu[k].gyro - rt.sim.imu[k].gyro).norm(), 1e-12) << k;
    ASSERT_NEAR(log.wheel[k].speed, rt.sim.wheel[k].speed, 1e-12) << k;
  }
  ASSERT_EQ(log.gnss.size(), rt.sim.gnss.size());
  ASSERT_GT(log.gnss.size(), 5u);
  for (size_t k = 0; k < log.gnss.size(); ++k) {
    const GnssFix& a = log.gnss[k];
    const GnssFix& b = rt.sim.gnss[k].fix;
    ASSERT_EQ(a.t_ns, b.t_ns);
    ASSERT_NEAR(a.lat_deg, b.lat_deg, 1e-12);
    ASSERT_NEAR(a.lon_deg, b.lon_deg, 1e-12);
    ASSERT_NEAR(a.alt_m, b.alt_m, 1e-9);
    ASSERT_LT((a.cov_enu - b.cov_enu).norm(), 1e-12);
    ASSERT_EQ(a.status, b.status);
  }
  EXPECT_LT((log.extrinsics.p_b_a - Eigen::Vector3d(0.2, -0.1, 1.1)).norm(), 1e-12);
}

// The writer states the encoder's noise as a density (oxts/noise.txt): 0.05 m/s on each sample
// at 100 Hz is 0.005 m/s/sqrt(Hz). The IMU densities are not stated (the configured ones stay).
TEST(KittiSimRoundTrip, StatesTheEncoderNoiseDensity) {
  const RoundTrip& rt = Shared();
  const sim::SimConfig c = SmallDrive();
  EXPECT_NEAR(rt.log.stated_noise.wheel_speed, c.wheel.sigma_mps / std::sqrt(c.imu.rate_hz), 1e-12);
  EXPECT_NEAR(rt.log.stated_noise.wheel_speed, 0.005, 1e-12);
  EXPECT_EQ(rt.log.stated_noise.gyro_white, 0.0);
  EXPECT_EQ(rt.log.stated_noise.wheel_lateral, 0.0);
  EXPECT_FALSE(rt.log.stated_noise.source.empty());
}

TEST(KittiSimRoundTrip, GroundTruthAndOxtsPoses) {
  const RoundTrip& rt = Shared();
  ASSERT_EQ(rt.log.ground_truth.size(), rt.sim.truth.size());
  for (size_t k = 0; k < rt.sim.truth.size(); ++k) {
    const StampedPose& g = rt.log.ground_truth[k];
    ASSERT_EQ(g.t_ns, rt.sim.truth[k].t_ns);
    ASSERT_LT((g.p - rt.sim.truth[k].p).norm(), 1e-9) << k;
    ASSERT_LT(so3::LogQ(g.q.conjugate() * rt.sim.truth[k].q).norm(), 1e-9) << k;
  }
  // The OXTS packets carry the same poses as lat/lon/alt + roll/pitch/yaw: read without
  // ground_truth.txt, the reader's ENU conversion and attitude convention must give them back.
  KittiReadOptions opt;
  opt.use_ground_truth_file = false;
  opt.read_velodyne = false;
  const SensorLog oxts = ReadKittiRaw(rt.written.drive_dir, opt);
  ASSERT_EQ(oxts.ground_truth.size(), rt.sim.truth.size());
  const Eigen::Vector3d p0 = rt.sim.truth[0].p;
  double max_dp = 0.0, max_dq = 0.0, max_excess = 0.0;
  for (size_t k = 0; k < rt.sim.truth.size(); ++k) {
    const double dist = (rt.sim.truth[k].p - p0).norm();
    const double dq = so3::LogQ(oxts.ground_truth[k].q.conjugate() * rt.sim.truth[k].q).norm();
    max_dp = std::max(max_dp, (oxts.ground_truth[k].p - (rt.sim.truth[k].p - p0)).norm());
    max_dq = std::max(max_dq, dq);
    // OXTS attitude is relative to the local level at the packet; the reader carries it into the
    // origin's ENU frame. Where the writer gives it relative to the origin's axes instead, the two
    // differ by the tilt between the two level frames, ~distance / earth radius, and no more.
    max_excess = std::max(max_excess, dq - 1.2 * dist / 6.36e6);
  }
  std::printf("[ info ] OXTS poses vs simulated truth: max %.2e m, max %.2e rad\n", max_dp, max_dq);
  EXPECT_LT(max_dp, 1e-6);
  EXPECT_LT(max_excess, 1e-9);
}

TEST(KittiSimRoundTrip, ScansAndExtrinsics) {
  const RoundTrip& rt = Shared();
  const SensorLog& log = rt.log;
  EXPECT_LT((log.extrinsics.T_b_l.p - rt.sim.T_b_l.p).norm(), 1e-12);
  EXPECT_LT(so3::LogQ(log.extrinsics.T_b_l.q.conjugate() * rt.sim.T_b_l.q).norm(), 1e-12);
  ASSERT_EQ(log.scans.size(), rt.sim.sweeps.size());
  ASSERT_GT(log.scans.size(), 3u);
  for (size_t k = 0; k < log.scans.size(); ++k) {
    EXPECT_EQ(log.scans[k].t_ns, rt.sim.sweeps[k].t_ns);
    EXPECT_EQ(log.scans[k].t_start_ns, rt.sim.sweeps[k].t_start_ns);
    EXPECT_EQ(log.scans[k].t_end_ns, rt.sim.sweeps[k].t_end_ns);
  }
  const size_t k = log.scans.size() / 2;
  const LidarScan read = log.LoadScan(k);
  const sim::SimulatedScan simulated = rt.sim.Sweep(k);
  ASSERT_EQ(read.points.size(), simulated.scan.points.size());
  for (size_t i = 0; i < read.points.size(); ++i) {
    ASSERT_EQ(read.points[i].x, simulated.scan.points[i].x);
    ASSERT_EQ(read.points[i].z, simulated.scan.points[i].z);
    ASSERT_EQ(read.points[i].intensity, simulated.scan.points[i].intensity);
  }
  // The merged stream is time-ordered across all four sensors.
  const auto ev = log.Events();
  EXPECT_EQ(ev.size(), log.imu.size() + log.gnss.size() + log.wheel.size() + log.scans.size());
  for (size_t i = 1; i < ev.size(); ++i) ASSERT_LE(ev[i - 1].t_ns, ev[i].t_ns);
}

}  // namespace
}  // namespace fusemap
