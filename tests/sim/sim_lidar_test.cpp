// Simulated sweeps of the static world, carried into the world frame with the true poses at each
// point's firing time (recovered from its azimuth, as a reader of KITTI files must), land on the
// surfaces they hit: exactly without range noise, at the range-noise level with it. With one
// pose per sweep instead (no deskew) they do not: the motion distortion is real.
#include <gtest/gtest.h>

#include <cmath>

#include "fusemap/sim/simulate.h"
#include "sim_test_util.h"

namespace fusemap::sim {
namespace {

using test::TruthAt;

struct MapError {
  double rms = 0.0, max = 0.0;
  size_t n = 0, ground = 0;
};

MapError Evaluate(const SimResult& r, size_t k0, size_t k1, bool deskew) {
  MapError e;
  double s2 = 0.0;
  for (size_t k = k0; k < k1; ++k) {
    const SimulatedScan s = r.Sweep(k);
    const SweepTimes& st = r.sweeps[k];
    const SE3 T_mid = TruthAt(r, st.t_ns) * r.T_b_l;
    for (size_t i = 0; i < s.scan.points.size(); ++i) {
      const LidarPoint& p = s.scan.points[i];
      const double az = std::atan2(p.y, p.x);
      const int64_t t =
          st.t_start_ns +
          static_cast<int64_t>(std::llround((M_PI - az) / (2.0 * M_PI) *
                                            static_cast<double>(st.t_end_ns - st.t_start_ns)));
      const SE3 T_w_l = deskew ? TruthAt(r, t) * r.T_b_l : T_mid;
      const Eigen::Vector3d pw = T_w_l * Eigen::Vector3d(p.x, p.y, p.z);
      const double d = r.world->SurfaceDistance(s.hit_id[i], pw);
      s2 += d * d;
      e.max = std::max(e.max, d);
      ++e.n;
      e.ground += s.hit_id[i] == World::kGroundId ? 1 : 0;
    }
  }
  e.rms = std::sqrt(s2 / static_cast<double>(e.n));
  return e;
}

SimConfig Moving(double range_noise) {
  SimConfig c = test::ShortDrive(11);
  c.lidar.range_noise_m = range_noise;
  return c;
}

// Sweeps well into the drive, where the car moves at speed.
size_t FirstMovingSweep(const SimResult& r) {
  for (size_t k = 0; k < r.sweeps.size(); ++k) {
    const double t = r.TrajTime(r.sweeps[k].t_ns);
    if (r.trajectory->Eval(t).v.norm() > 6.0) return k;
  }
  return r.sweeps.size();
}

TEST(SimLidar, ExactWithoutRangeNoise) {
  const SimResult r = SimulateDrive(Moving(0.0));
  const size_t k = FirstMovingSweep(r);
  ASSERT_LT(k + 5, r.sweeps.size());
  const MapError e = Evaluate(r, k, k + 5, true);
  EXPECT_GT(e.n, 20000u);
  EXPECT_GT(e.ground, e.n / 5);
  EXPECT_LT(e.max, 3e-3);  // float32 storage and the 10 ms pose interpolation
  EXPECT_LT(e.rms, 5e-4);
}

TEST(SimLidar, SharpAtTheRangeNoiseLevelAndBlurredWithoutDeskew) {
  const SimResult r = SimulateDrive(Moving(0.02));
  const size_t k = FirstMovingSweep(r);
  ASSERT_LT(k + 5, r.sweeps.size());
  const MapError e = Evaluate(r, k, k + 5, true);
  EXPECT_LT(e.rms, 0.02);  // point-to-surface is the range noise projected on the normal
  EXPECT_GT(e.rms, 0.005);
  const MapError blurred = Evaluate(r, k, k + 5, false);
  EXPECT_GT(blurred.rms, 5.0 * e.rms);
}

TEST(SimLidar, FrameBeamsAndRange) {
  SimConfig c = Moving(0.0);
  c.lidar.beams = 64;
  const SimResult r = SimulateDrive(c);
  const SimulatedScan s = r.Sweep(3);
  double el_min = 1e9, el_max = -1e9, r_max = 0;
  for (const LidarPoint& p : s.scan.points) {
    const double rng = std::sqrt(p.x * p.x + p.y * p.y + p.z * p.z);
    const double el = std::asin(p.z / rng) * 180.0 / M_PI;
    el_min = std::min(el_min, el);
    el_max = std::max(el_max, el);
    r_max = std::max(r_max, rng);
    EXPECT_GE(p.intensity, 0.0f);
    EXPECT_LE(p.intensity, 1.0f);
    EXPECT_LE(std::abs(p.dt_s), 0.05f);
  }
  EXPECT_NEAR(el_min, -24.8, 0.05);
  EXPECT_NEAR(el_max, 2.0, 0.05);
  EXPECT_LE(r_max, c.lidar.max_range_m + 1e-3);
  EXPECT_GE(s.scan.t_end_ns - s.scan.t_start_ns, 99999999);
  // The lidar sits ~1.73 m above the road: the lowest beam's ground points are ~4 m away.
  EXPECT_NEAR(r.T_b_l.p.z(), 0.80, 0.01);
}

TEST(SimLidar, NeverInsideTheRoadway) {
  // No primitive comes within 2.6 m of the driven path (the car's half width plus a margin).
  const SimResult r = SimulateDrive(test::ShortDrive(5));
  for (double t = 0.0; t < r.trajectory->t_end(); t += 0.5) {
    const Eigen::Vector3d p = r.trajectory->Eval(t).p;
    for (size_t i = 0; i < r.world->primitives().size(); ++i) {
      const Primitive& q = r.world->primitives()[i];
      const Eigen::Vector3d at(p.x(), p.y(),
                               q.center.z() + (q.kind == Primitive::Kind::kCylinder ? 1.0 : 0.0));
      ASSERT_GT(r.world->SurfaceDistance(static_cast<uint32_t>(i), at), 1.5)
          << "primitive " << i << " at t = " << t;
    }
  }
}

}  // namespace
}  // namespace fusemap::sim
