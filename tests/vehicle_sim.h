// Closed-form ground-vehicle drives for the wheel-encoder tests: the odometry frame o moves along
// its own x axis (no side slip), heading and pitch follow the velocity, no roll. The body frame b
// rides on the same rigid body at T_b_o. Gives the true poses, the true gyro (in b), the true
// encoder speed of o and the true specific force (in b).
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cmath>
#include <functional>
#include <random>
#include <vector>

#include "fusemap/core/conventions.h"
#include "fusemap/core/se3.h"
#include "fusemap/core/so3.h"
#include "fusemap/core/types.h"
#include "fusemap/preintegration/odometer_preintegration.h"

namespace fusemap::test {

/// Position of o and its first two time derivatives at t [s].
struct PathPoint {
  Eigen::Vector3d p, v, a;
};
using Path = std::function<PathPoint(double)>;

inline Path StraightPath(double speed) {
  return [speed](double t) { return PathPoint{{speed * t, 0, 0}, {speed, 0, 0}, {0, 0, 0}}; };
}
inline Path CirclePath(double radius, double speed) {
  const double c = speed / radius;
  return [=](double t) {
    return PathPoint{{radius * std::sin(c * t), radius * (1 - std::cos(c * t)), 0},
                     {speed * std::cos(c * t), speed * std::sin(c * t), 0},
                     {-speed * c * std::sin(c * t), speed * c * std::cos(c * t), 0}};
  };
}
/// Straight up an incline of `slope_rad`, accelerating from v0 at `acc`.
inline Path SlopePath(double slope_rad, double v0, double acc) {
  const Eigen::Vector3d d(std::cos(slope_rad), 0, std::sin(slope_rad));
  return [=](double t) {
    return PathPoint{(v0 * t + 0.5 * acc * t * t) * d, (v0 + acc * t) * d, acc * d};
  };
}
/// A figure of eight of half-size (ax, ay) over gentle hills of height hz, period `period` s.
inline Path FigureEightPath(double ax, double ay, double hz, double period) {
  const double c = 2 * M_PI / period;
  return [=](double t) {
    const double s1 = std::sin(c * t), c1 = std::cos(c * t);
    const double s2 = std::sin(2 * c * t), c2 = std::cos(2 * c * t);
    return PathPoint{{ax * s1, ay * s2, hz * s2},
                     {ax * c * c1, 2 * ay * c * c2, 2 * hz * c * c2},
                     {-ax * c * c * s1, -4 * ay * c * c * s2, -4 * hz * c * c * s2}};
  };
}

class VehicleSim {
 public:
  VehicleSim(Path path, const SE3& T_b_o) : path_(std::move(path)), T_b_o_(T_b_o) {}

  /// Attitude of o and its body rate (in o) at t.
  void Attitude(double t, Eigen::Matrix3d* R_w_o, Eigen::Vector3d* omega_o) const {
    const PathPoint q = path_(t);
    const double h = std::hypot(q.v.x(), q.v.y());
    const double h_dot = (q.v.x() * q.a.x() + q.v.y() * q.a.y()) / h;
    const double psi = std::atan2(q.v.y(), q.v.x());
    const double psi_dot = (q.v.x() * q.a.y() - q.v.y() * q.a.x()) / (h * h);
    const double beta = -std::atan2(q.v.z(), h);  // rotation about y: nose up is negative
    const double beta_dot = -(h * q.a.z() - q.v.z() * h_dot) / (h * h + q.v.z() * q.v.z());
    const Eigen::Matrix3d Ry = Eigen::AngleAxisd(beta, Eigen::Vector3d::UnitY()).toRotationMatrix();
    *R_w_o = Eigen::AngleAxisd(psi, Eigen::Vector3d::UnitZ()).toRotationMatrix() * Ry;
    *omega_o =
        Ry.transpose() * Eigen::Vector3d::UnitZ() * psi_dot + Eigen::Vector3d::UnitY() * beta_dot;
  }

  /// True body pose T_w_b at t.
  SE3 PoseB(double t) const {
    Eigen::Matrix3d R_w_o;
    Eigen::Vector3d w;
    Attitude(t, &R_w_o, &w);
    const SE3 T_w_o(R_w_o, path_(t).p);
    return T_w_o * T_b_o_.Inverse();
  }
  double Speed(double t) const { return path_(t).v.norm(); }
  Eigen::Vector3d Gyro(double t) const {
    Eigen::Matrix3d R;
    Eigen::Vector3d w;
    Attitude(t, &R, &w);
    return T_b_o_.R() * w;
  }
  /// Velocity of b in w.
  Eigen::Vector3d VelocityB(double t) const {
    Eigen::Matrix3d R_w_o;
    Eigen::Vector3d w;
    Attitude(t, &R_w_o, &w);
    const Eigen::Vector3d p_o_b = T_b_o_.Inverse().p;
    return path_(t).v + R_w_o * w.cross(p_o_b);
  }
  /// Specific force in b (angular acceleration by central differences).
  Eigen::Vector3d SpecificForce(double t) const {
    Eigen::Matrix3d R_w_o, R_tmp;
    Eigen::Vector3d w, wp, wm;
    Attitude(t, &R_w_o, &w);
    const double h = 1e-5;
    Attitude(t + h, &R_tmp, &wp);
    Attitude(t - h, &R_tmp, &wm);
    const Eigen::Vector3d w_dot = (wp - wm) / (2 * h);
    const Eigen::Vector3d p_o_b = T_b_o_.Inverse().p;
    const Eigen::Vector3d a_b_w =
        path_(t).a + R_w_o * (w_dot.cross(p_o_b) + w.cross(w.cross(p_o_b)));
    return PoseB(t).q.conjugate() * (a_b_w - GravityW());
  }

  /// Noise-free odometer samples over [t0, t1] at rate_hz.
  std::vector<OdometerSample> Samples(double t0, double t1, double rate_hz) const {
    std::vector<OdometerSample> out;
    const int n = static_cast<int>(std::lround((t1 - t0) * rate_hz));
    for (int k = 0; k <= n; ++k) {
      const double t = t0 + k / rate_hz;
      out.push_back({SecToNs(t), Gyro(t), Speed(t)});
    }
    return out;
  }

 private:
  Path path_;
  SE3 T_b_o_;
};

}  // namespace fusemap::test
