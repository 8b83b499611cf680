#include "fusemap/preintegration/imu_scenario.h"

#include <cmath>
#include <random>

#include "fusemap/core/conventions.h"
#include "fusemap/core/so3.h"

namespace fusemap {

using Eigen::Quaterniond;
using Eigen::Vector3d;

ImuScenario ImuScenario::AtRest(const Quaterniond& R0, const Vector3d& p0) {
  return ConstantRateAndAcceleration(R0, p0, Vector3d::Zero(), Vector3d::Zero(), Vector3d::Zero());
}

ImuScenario ImuScenario::ConstantRateAndAcceleration(const Quaterniond& R0, const Vector3d& p0,
                                                     const Vector3d& v0, const Vector3d& omega_b,
                                                     const Vector3d& a_w) {
  ImuScenario s;
  s.kind_ = Kind::kConstant;
  s.R0_ = R0.normalized();
  s.p0_ = p0;
  s.v0_ = v0;
  s.omega_b_ = omega_b;
  s.a_w_ = a_w;
  return s;
}

ImuScenario ImuScenario::Circle(double radius, double speed) {
  ImuScenario s;
  s.kind_ = Kind::kCircle;
  s.radius_ = radius;
  s.rate_ = speed / radius;
  return s;
}

NavState ImuScenario::StateAt(double t) const {
  NavState x;
  x.t_ns = SecToNs(t);
  if (kind_ == Kind::kConstant) {
    x.q = R0_ * so3::ExpQ(omega_b_ * t);
    x.p = p0_ + v0_ * t + 0.5 * a_w_ * t * t;
    x.v = v0_ + a_w_ * t;
  } else {
    const double a = rate_ * t;
    x.p = Vector3d(radius_ * std::cos(a), radius_ * std::sin(a), 0.0);
    x.v = radius_ * rate_ * Vector3d(-std::sin(a), std::cos(a), 0.0);
    x.q = Quaterniond(Eigen::AngleAxisd(a + M_PI / 2.0, Vector3d::UnitZ()));
  }
  return x;
}

Vector3d ImuScenario::SpecificForce(double t) const {
  const NavState x = StateAt(t);
  Vector3d a_w = a_w_;
  if (kind_ == Kind::kCircle) {
    const double a = rate_ * t;
    a_w = -radius_ * rate_ * rate_ * Vector3d(std::cos(a), std::sin(a), 0.0);
  }
  return x.q.conjugate() * (a_w - GravityW());
}

Vector3d ImuScenario::BodyRate(double /*t*/) const {
  if (kind_ == Kind::kConstant) return omega_b_;
  return Vector3d(0.0, 0.0, rate_);
}

std::vector<ImuSample> SimulateImu(const ImuScenario& scenario, double t0, double t1,
                                   const ImuSimOptions& options, std::vector<Vector3d>* true_ba,
                                   std::vector<Vector3d>* true_bg) {
  const int64_t t0_ns = SecToNs(t0), t1_ns = SecToNs(t1);
  const double period = 1.0 / options.rate_hz;
  const int64_t n = static_cast<int64_t>(std::llround((t1 - t0) * options.rate_hz));
  std::mt19937 rng(options.seed);
  std::normal_distribution<double> unit(0.0, 1.0);
  const auto gauss3 = [&] { return Vector3d(unit(rng), unit(rng), unit(rng)); };

  Vector3d ba = options.ba0, bg = options.bg0;
  std::vector<ImuSample> out;
  out.reserve(static_cast<size_t>(n + 1));
  if (true_ba) true_ba->clear();
  if (true_bg) true_bg->clear();
  for (int64_t k = 0; k <= n; ++k) {
    // The last stamp is exactly t1 so that intervals end on it.
    const int64_t t_ns = k == n ? t1_ns : t0_ns + SecToNs(static_cast<double>(k) * period);
    const double t = NsToSec(t_ns);
    ImuSample s;
    s.t_ns = t_ns;
    s.acc = scenario.SpecificForce(t) + ba;
    s.gyro = scenario.BodyRate(t) + bg;
    if (options.add_noise) {
      const double sq = std::sqrt(period);
      s.acc += gauss3().cwiseProduct(options.noise.AccWhite() / sq);  // per axis
      s.gyro += gauss3().cwiseProduct(options.noise.GyroWhite() / sq);
    }
    out.push_back(s);
    if (true_ba) true_ba->push_back(ba);
    if (true_bg) true_bg->push_back(bg);
    if (options.add_noise) {
      const double sq = std::sqrt(period);
      ba += gauss3() * (options.noise.acc_bias_rw * sq);
      bg += gauss3() * (options.noise.gyro_bias_rw * sq);
    }
  }
  return out;
}

std::vector<NavState> ScenarioGroundTruth(const ImuScenario& scenario,
                                          const std::vector<ImuSample>& imu,
                                          const std::vector<Vector3d>& true_ba,
                                          const std::vector<Vector3d>& true_bg, size_t every) {
  std::vector<NavState> gt;
  for (size_t k = 0; k < imu.size(); k += every) {
    NavState x = scenario.StateAt(NsToSec(imu[k].t_ns));
    x.t_ns = imu[k].t_ns;
    x.ba = true_ba[k];
    x.bg = true_bg[k];
    gt.push_back(x);
  }
  return gt;
}

}  // namespace fusemap
