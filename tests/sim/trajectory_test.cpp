// The C2 trajectory: spline derivatives and the body rate agree with central differences, and
// the city drive is vehicle-like (loops, bounded speed and acceleration, yaw along the velocity).
#include "fusemap/sim/trajectory.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <utility>
#include <vector>

#include "fusemap/core/error.h"
#include "fusemap/core/so3.h"
#include "fusemap/sim/city.h"
#include "fusemap/sim/spline.h"
#include "sim_test_util.h"

namespace fusemap::sim {
namespace {

TEST(CubicBSpline, DerivativesMatchCentralDifferences) {
  std::vector<double> t, y;
  for (int k = 0; k <= 200; ++k) {
    t.push_back(0.05 * k);
    y.push_back(std::sin(0.7 * t.back()) + 0.1 * t.back() * t.back());
  }
  const CubicBSpline s = CubicBSpline::Fit(t, y, 0.0, 10.0, 0.25, 0.0);
  for (double q = 0.3; q < 9.7; q += 0.37) {
    const double h = 1e-5;
    const SplineValue v = s.Eval(q), a = s.Eval(q - h), b = s.Eval(q + h);
    EXPECT_NEAR(v.df, (b.f - a.f) / (2 * h), 1e-6);
    EXPECT_NEAR(v.ddf, (b.df - a.df) / (2 * h), 1e-5);
    EXPECT_NEAR(v.f, std::sin(0.7 * q) + 0.1 * q * q, 1e-3);  // a fit, close to the data
  }
  // C2 across a knot: value, rate and acceleration continuous.
  const double knot = 2.5, e = 1e-9;
  EXPECT_NEAR(s.Eval(knot - e).ddf, s.Eval(knot + e).ddf, 1e-6);
}

TEST(Trajectory, BodyRateAndVelocityMatchFiniteDifferences) {
  const CityDrive d = BuildCityDrive(test::ShortDrive());
  const Trajectory tr = Trajectory::Fit(d.samples, 0.2, 1e-3);
  for (double t = 2.0; t < tr.t_end() - 1.0; t += 3.1) {
    const double h = 1e-4;
    const BodyState s = tr.Eval(t);
    const SE3 a = tr.Pose(t - h), b = tr.Pose(t + h);
    const Eigen::Vector3d w_fd = so3::LogQ(a.q.conjugate() * b.q) / (2 * h);
    EXPECT_LT((w_fd - s.omega_b).norm(), 1e-6 + 1e-5 * s.omega_b.norm()) << "t = " << t;
    EXPECT_LT(((b.p - a.p) / (2 * h) - s.v).norm(), 1e-6) << "t = " << t;
    const Eigen::Vector3d a_fd = (tr.Eval(t + h).v - tr.Eval(t - h).v) / (2 * h);
    EXPECT_LT((a_fd - s.a).norm(), 1e-4) << "t = " << t;
  }
}

// A car's path sampled at 10 Hz whose stated yaw jitters against the path (0.6 Hz, 2 deg) and
// carries an offset (1.1 deg), and whose pitch is off the climb by 0.6 deg: the given poses of a
// KITTI odometry sequence are like that. `speed_sign` -1 drives it backwards, facing the other way.
std::vector<MotionSample> JitteredCarPath(double speed_sign) {
  std::vector<MotionSample> out;
  Eigen::Vector3d p = Eigen::Vector3d::Zero();
  double psi = 0.0;
  const double h = 1e-3, slope = 0.03;
  for (int k = 0; k <= 60000; ++k) {
    const double t = h * k;
    const double speed = 8.0 * std::clamp((t - 3.0) / 5.0, 0.0, 1.0);  // stands 3 s, then 8 m/s
    const double curvature = (t > 20.0 && t < 40.0) ? 0.02 : 0.0;      // a 50 m radius turn
    if (k % 100 == 0) {
      MotionSample s;
      s.t = t;
      s.p = p;
      s.roll = 0.01;
      s.yaw = psi + 0.035 * std::sin(2.0 * M_PI * 0.6 * t) + 0.02;
      s.pitch = -speed_sign * std::atan(slope) + 0.01;
      out.push_back(s);
    }
    psi += h * speed * curvature;
    p += h * speed_sign * speed * Eigen::Vector3d(std::cos(psi), std::sin(psi), slope);
  }
  return out;
}

// The largest angle of the body velocity off the forward axis (sideways, vertical) above 2 m/s.
std::pair<double, double> MaxSlip(const Trajectory& tr, double speed_sign) {
  double lateral = 0.0, vertical = 0.0;
  for (double t = 0.0; t < tr.t_end(); t += 0.05) {
    const BodyState s = tr.Eval(t);
    if (s.v.norm() < 2.0) continue;
    const Eigen::Vector3d vb = speed_sign * (s.q.conjugate() * s.v);
    EXPECT_GT(vb.x(), 0.0) << "t = " << t;  // forward, or backwards when driven so
    lateral = std::max(lateral, std::abs(std::atan2(vb.y(), vb.x())));
    vertical = std::max(vertical, std::abs(std::atan2(vb.z(), vb.x())));
  }
  return {lateral, vertical};
}

TEST(HeadingFromMotion, TurnsAJitteredHeadingToThePathForwardsAndBackwards) {
  for (const double sign : {1.0, -1.0}) {
    const std::vector<MotionSample> given = JitteredCarPath(sign);
    const std::vector<MotionSample> turned = HeadingFromMotion(given, 0.2, 10.0);
    const auto [lat0, vert0] = MaxSlip(Trajectory::Fit(given, 0.2, 1e-3), sign);
    const auto [lat, vert] = MaxSlip(Trajectory::Fit(turned, 0.2, 1e-3), sign);
    // As given: 2 deg of jitter plus 1.1 deg of offset sideways, 0.6 deg vertically.
    EXPECT_GT(lat0, 0.05) << sign;
    EXPECT_GT(vert0, 0.009) << sign;
    // Turned: what is left is the light final fit's own, 0.01 deg sideways and 0.015 deg
    // vertically at most (backwards); bounded at 1.5 times that.
    EXPECT_LT(lat, 2.6e-4) << sign;
    EXPECT_LT(vert, 3.8e-4) << sign;
    ASSERT_EQ(turned.size(), given.size());
    double max_moved = 0.0;
    for (size_t k = 0; k < given.size(); ++k) {
      EXPECT_EQ(turned[k].t, given[k].t);
      max_moved = std::max(max_moved, (turned[k].p - given[k].p).norm());
      EXPECT_EQ(turned[k].roll, given[k].roll);
      if (given[k].t < 3.0) {  // standing: the pose as given
        EXPECT_EQ(turned[k].yaw, given[k].yaw) << k;
        EXPECT_EQ(turned[k].pitch, given[k].pitch) << k;
      }
      // Unwrapped: never a turn of more than the jitter and offset from the given yaw.
      EXPECT_LT(std::abs(turned[k].yaw - given[k].yaw), 0.06) << k;
    }
    // The smoothed path: 24 mm off the given one at most, where the turn starts suddenly.
    EXPECT_LT(max_moved, 0.035) << sign;
  }
  EXPECT_THROW(HeadingFromMotion(JitteredCarPath(1.0), 0.2, 10.0, 0.0), Error);
  EXPECT_THROW(HeadingFromMotion({}, 0.2, 10.0), Error);
}

TEST(CityDrive, VehicleLikeWithLoops) {
  SimConfig c;  // the default 1.5 km drive
  const CityDrive d = BuildCityDrive(c);
  EXPECT_GT(d.repeated_streets, 0);
  EXPECT_NEAR(d.route_length_m, c.city.length_m, c.city.block_m + 50.0);
  const Trajectory tr = Trajectory::Fit(d.samples, c.trajectory.knot_s, c.trajectory.smoothing);
  double max_v = 0, max_a_lat = 0, max_a_lon = 0, max_slip = 0, z_lo = 0, z_hi = 0;
  for (double t = 0.0; t < tr.t_end(); t += 0.05) {
    const BodyState s = tr.Eval(t);
    const Eigen::Vector3d vb = s.q.conjugate() * s.v, ab = s.q.conjugate() * s.a;
    max_v = std::max(max_v, s.v.norm());
    max_a_lat = std::max(max_a_lat, std::abs(ab.y()));
    max_a_lon = std::max(max_a_lon, std::abs(ab.x()));
    if (s.v.norm() > 2.0) max_slip = std::max(max_slip, std::abs(std::atan2(vb.y(), vb.x())));
    z_lo = std::min(z_lo, s.p.z());
    z_hi = std::max(z_hi, s.p.z());
  }
  EXPECT_LT(max_v, c.city.max_speed_mps * 1.02);
  EXPECT_GT(max_v, c.city.max_speed_mps * 0.9);
  EXPECT_LT(max_a_lat, c.city.corner_lat_acc * 1.3);
  EXPECT_LT(max_a_lon, std::max(c.city.max_accel, c.city.max_decel) * 1.3);
  EXPECT_LT(max_slip, 0.02);    // yaw along the velocity
  EXPECT_GT(z_hi - z_lo, 1.0);  // some slope
  const BodyState s0 = tr.Eval(0.0);
  EXPECT_LT(s0.v.norm(), 1e-3);  // starts standing still
}

TEST(CityDrive, DeterministicForASeedAndDifferentOtherwise) {
  const CityDrive a = BuildCityDrive(test::ShortDrive(3)), b = BuildCityDrive(test::ShortDrive(3));
  const CityDrive c = BuildCityDrive(test::ShortDrive(4));
  ASSERT_EQ(a.samples.size(), b.samples.size());
  for (size_t i = 0; i < a.samples.size(); ++i) ASSERT_EQ(a.samples[i].p, b.samples[i].p);
  EXPECT_EQ(a.world.primitives().size(), b.world.primitives().size());
  EXPECT_NE(a.world.primitives().size(), c.world.primitives().size());
}

}  // namespace
}  // namespace fusemap::sim
