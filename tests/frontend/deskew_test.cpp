// Deskew against closed-form motion: points of a static scene observed from a lidar moving with
// constant velocity (and rotating) are brought back exactly to the reference-time frame, from
// the velocity or from gyro samples in a body frame mounted with a non-trivial T_b_l.
#include "fusemap/frontend/deskew.h"

#include <gtest/gtest.h>

#include <random>

#include "fusemap/core/so3.h"

namespace fusemap::frontend {
namespace {

struct Observed {
  std::vector<Eigen::Vector3d> measured;  // lidar frame at each point's time
  std::vector<Eigen::Vector3d> truth;     // lidar frame at the reference time
  std::vector<float> dt;
};

// True motion of the lidar: T_ref_t(dt) = (Exp(w dt), v dt).
Observed Observe(const Eigen::Vector3d& v, const Eigen::Vector3d& w) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-30.0, 30.0), ut(-0.05, 0.05);
  Observed o;
  for (int i = 0; i < 2000; ++i) {
    const Eigen::Vector3d p_ref(u(rng), u(rng), 0.1 * u(rng));
    const double dt = ut(rng);
    const SE3 T_ref_t(so3::ExpQ(w * dt), v * dt);
    o.truth.push_back(p_ref);
    o.measured.push_back(T_ref_t.Inverse() * p_ref);
    o.dt.push_back(static_cast<float>(dt));
  }
  return o;
}

// p_ref = T_ref_t(dt_i) * p_i, as the odometry writes each valid point (odometry_step.cpp).
void DeskewPoints(std::vector<Eigen::Vector3d>& points, const std::vector<float>& dt_s,
                  const SweepMotion& motion) {
  if (motion.IsIdentity()) return;
  for (size_t i = 0; i < points.size(); ++i) points[i] = motion.At(dt_s[i]) * points[i];
}

double MaxError(const std::vector<Eigen::Vector3d>& a, const std::vector<Eigen::Vector3d>& b) {
  double m = 0.0;
  for (size_t i = 0; i < a.size(); ++i) m = std::max(m, (a[i] - b[i]).norm());
  return m;
}

TEST(Deskew, ConstantVelocityRecoversReferenceFrame) {
  const Eigen::Vector3d v(10.0, 0.5, 0.0), w(0.0, 0.02, 0.6);
  Observed o = Observe(v, w);
  const double before = MaxError(o.measured, o.truth);
  DeskewPoints(o.measured, o.dt, SweepMotion::ConstantVelocity(v, w, -0.05, 0.05));
  EXPECT_GT(before, 0.5);
  EXPECT_LT(MaxError(o.measured, o.truth), 2e-3);  // grid interpolation error only
}

TEST(Deskew, GyroRotationThroughExtrinsics) {
  // Body rotates at omega_b; the lidar frame is rotated and offset from the body.
  const SE3 T_b_l(so3::ExpQ(Eigen::Vector3d(0.02, -0.3, 1.2)), Eigen::Vector3d(0.8, -0.3, 0.8));
  const Eigen::Vector3d omega_b(0.05, -0.02, 0.7);
  const Eigen::Vector3d omega_l = T_b_l.q.conjugate() * omega_b;
  const Eigen::Vector3d v_l(8.0, 0.0, 0.1);
  Observed o = Observe(v_l, omega_l);
  std::vector<ImuSample> imu;
  const int64_t t_ref = 5'000'000'000;
  for (int k = -10; k <= 10; ++k) {
    ImuSample s;
    s.t_ns = t_ref + k * 10'000'000;
    s.gyro = omega_b;
    imu.push_back(s);
  }
  DeskewPoints(o.measured, o.dt, SweepMotion::FromImu(imu, t_ref, -0.05, 0.05, T_b_l, v_l));
  EXPECT_LT(MaxError(o.measured, o.truth), 2e-3);
}

TEST(Deskew, IdentityMotionLeavesPoints) {
  Observed o = Observe(Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero());
  const auto copy = o.measured;
  DeskewPoints(o.measured, o.dt, SweepMotion());
  EXPECT_EQ(MaxError(o.measured, copy), 0.0);
}

TEST(Deskew, AzimuthTimesClockwiseStampFacingForward) {
  LidarScan s;
  auto add = [&](float x, float y) {
    LidarPoint p;
    p.x = x;
    p.y = y;
    s.points.push_back(p);
  };
  add(10, 0);       // forward: the stamp
  add(0, 10);       // left: a quarter turn before (clockwise spin passes left, then front)
  add(0, -10);      // right: a quarter turn after
  add(-10, 1e-3f);  // just left of behind: the sweep start
  AssignAzimuthTimes(s, 0.1);
  EXPECT_TRUE(s.has_point_times);
  EXPECT_NEAR(s.points[0].dt_s, 0.0, 1e-7);
  EXPECT_NEAR(s.points[1].dt_s, -0.025, 1e-7);
  EXPECT_NEAR(s.points[2].dt_s, 0.025, 1e-7);
  EXPECT_NEAR(s.points[3].dt_s, -0.05, 1e-5);
}

}  // namespace
}  // namespace fusemap::frontend
