#include "fusemap/testing/simulated_drive.h"

#include <algorithm>
#include <cmath>
#include <random>

#include "fusemap/backend/keyframe_graph.h"
#include "fusemap/core/conventions.h"
#include "fusemap/core/error.h"
#include "fusemap/core/so3.h"
#include "fusemap/preintegration/imu_samples.h"

namespace fusemap {
namespace {

using Eigen::Matrix3d;
using Eigen::Vector3d;

Vector3d Gauss3(std::mt19937& rng, double s0, double s1, double s2) {
  std::normal_distribution<double> n(0.0, 1.0);
  return {s0 * n(rng), s1 * n(rng), s2 * n(rng)};
}

/// A relative pose X observed with right error e ~ N(0, diag): Z = X E(e)^-1, E = (Exp(e_theta),
/// e_p), so that Log6(Z^-1 X) = e, the residual the relative-pose factor assumes.
SE3 Observe(const SE3& X, std::mt19937& rng, double sp, double st) {
  const Vector3d ep = Gauss3(rng, sp, sp, sp);
  const Vector3d et = Gauss3(rng, st, st, st);
  const SE3 E(so3::ExpQ(et), ep);
  return X * E.Inverse();
}

Matrix6d DiagCov(double sp, double st) {
  Matrix6d c = Matrix6d::Zero();
  c.diagonal() << sp * sp, sp * sp, sp * sp, st * st, st * st, st * st;
  return c;
}

}  // namespace

TrajectoryPoint SimulatedTrajectory(const SimulatedDriveOptions& o, double t) {
  const double r = o.radius_m, w = o.speed_mps / o.radius_m, h = o.wave_height_m;
  const double c = std::cos(w * t), s = std::sin(w * t);
  TrajectoryPoint tp;
  const Vector3d p(r * c, r * s, h * std::sin(3 * w * t));
  tp.v_w = Vector3d(-r * w * s, r * w * c, 3 * h * w * std::cos(3 * w * t));
  tp.a_w = Vector3d(-r * w * w * c, -r * w * w * s, -9 * h * w * w * std::sin(3 * w * t));
  // Z-Y-X Euler angles: yaw along the circle's tangent, small sinusoidal pitch and roll.
  const double a_th = 0.03, a_ph = 0.04;
  const double psi = w * t + M_PI / 2, psi_d = w;
  const double th = a_th * std::sin(2 * w * t), th_d = 2 * w * a_th * std::cos(2 * w * t);
  const double ph = a_ph * std::sin(3 * w * t + 1.0),
               ph_d = 3 * w * a_ph * std::cos(3 * w * t + 1.0);
  const Eigen::Quaterniond q = Eigen::AngleAxisd(psi, Vector3d::UnitZ()) *
                               Eigen::AngleAxisd(th, Vector3d::UnitY()) *
                               Eigen::AngleAxisd(ph, Vector3d::UnitX());
  tp.T_w_b = SE3(q, p);
  tp.omega_b = Vector3d(ph_d - psi_d * std::sin(th),
                        th_d * std::cos(ph) + psi_d * std::sin(ph) * std::cos(th),
                        -th_d * std::sin(ph) + psi_d * std::cos(ph) * std::cos(th));
  return tp;
}

SimulatedDrive SimulateDrive(const SimulatedDriveOptions& o) {
  if (o.num_keyframes < 2)
    throw ConfigError("sim.num_keyframes", "must be >= 2, got " + std::to_string(o.num_keyframes));
  if (!(o.keyframe_dt_s > 0) || !(o.imu_rate_hz * o.keyframe_dt_s >= 2)) {
    throw ConfigError("sim.keyframe_dt_s", "needs at least two IMU samples per key-frame interval");
  }
  if (o.loop_every < 1 || o.gnss_every < 1) throw ConfigError("sim.loop_every", "must be >= 1");
  std::mt19937 rng(o.seed);
  SimulatedDrive d;
  d.options = o;
  const int n = o.num_keyframes;
  const int samples_per_kf = static_cast<int>(std::lround(o.keyframe_dt_s * o.imu_rate_hz));
  const double dt_imu = o.keyframe_dt_s / samples_per_kf;

  // IMU samples (also when o.imu is off, the biases still define the true states).
  Vector3d ba = o.true_ba, bg = o.true_bg;
  std::vector<std::pair<Vector3d, Vector3d>> bias_at_kf;
  const int num_samples = (n - 1) * samples_per_kf + 1;
  const ImuNoise& nz = o.imu_noise;
  for (int s = 0; s < num_samples; ++s) {
    const double t = s * o.keyframe_dt_s / samples_per_kf;
    if (s % samples_per_kf == 0) bias_at_kf.emplace_back(ba, bg);
    if (o.imu) {
      const TrajectoryPoint tp = SimulatedTrajectory(o, t);
      const Matrix3d R = tp.T_w_b.R();
      ImuSample m;
      m.t_ns = SecToNs(t);
      const double sa = nz.acc_white / std::sqrt(dt_imu), sg = nz.gyro_white / std::sqrt(dt_imu);
      m.acc = R.transpose() * (tp.a_w - GravityW()) + ba + Gauss3(rng, sa, sa, sa);
      m.gyro = tp.omega_b + bg + Gauss3(rng, sg, sg, sg);
      d.imu_samples.push_back(m);
    }
    const double sba = nz.acc_bias_rw * std::sqrt(dt_imu),
                 sbg = nz.gyro_bias_rw * std::sqrt(dt_imu);
    ba += Gauss3(rng, sba, sba, sba);
    bg += Gauss3(rng, sbg, sbg, sbg);
  }

  for (int k = 0; k < n; ++k) {
    const double t = k * o.keyframe_dt_s;
    const TrajectoryPoint tp = SimulatedTrajectory(o, t);
    NavState s;
    s.t_ns = SecToNs(t);
    s.p = tp.T_w_b.p;
    s.q = tp.T_w_b.q;
    s.v = tp.v_w;
    s.ba = bias_at_kf[k].first;
    s.bg = bias_at_kf[k].second;
    d.truth.push_back(s);
    NavState init = s;
    init.p += Gauss3(rng, o.init_sigma_p, o.init_sigma_p, o.init_sigma_p);
    init.q =
        (s.q * so3::ExpQ(Gauss3(rng, o.init_sigma_theta, o.init_sigma_theta, o.init_sigma_theta)))
            .normalized();
    init.v += Gauss3(rng, o.init_sigma_v, o.init_sigma_v, o.init_sigma_v);
    init.ba.setZero();
    init.bg.setZero();
    d.initial.push_back(init);
  }

  // Prior: the first true state observed with the prior's own noise.
  const double pp = 0.01, pt = 0.001, pv = 0.1, pba = 0.1, pbg = 0.01;
  d.prior_pose_cov = DiagCov(pp, pt);
  d.prior_speed_bias_cov.setZero();
  d.prior_speed_bias_cov.diagonal() << pv * pv, pv * pv, pv * pv, pba * pba, pba * pba, pba * pba,
      pbg * pbg, pbg * pbg, pbg * pbg;
  d.prior = d.truth[0];
  const SE3 T0(d.truth[0].q, d.truth[0].p);
  const SE3 T0_obs = T0 * SE3(so3::ExpQ(Gauss3(rng, pt, pt, pt)), Gauss3(rng, pp, pp, pp));
  d.prior.p = T0_obs.p;
  d.prior.q = T0_obs.q;
  d.prior.v += Gauss3(rng, pv, pv, pv);
  d.prior.ba = Vector3d::Zero();  // the bias prior is centred at zero; true biases are well inside
  d.prior.bg = Vector3d::Zero();
  d.initial[0].p = d.prior.p;
  d.initial[0].q = d.prior.q;

  const SE3 T_l_b = o.T_b_l.Inverse();
  const Matrix6d lidar_cov = DiagCov(o.lidar_sigma_p, o.lidar_sigma_theta);
  for (int k = 1; k < n; ++k) {
    const SE3 Ti(d.truth[k - 1].q, d.truth[k - 1].p), Tj(d.truth[k].q, d.truth[k].p);
    const SE3 X_l = T_l_b * Ti.Inverse() * Tj * o.T_b_l;  // T_li_lj
    d.lidar.push_back(
        {k - 1, k, Observe(X_l, rng, o.lidar_sigma_p, o.lidar_sigma_theta), lidar_cov});
    if (o.imu) {
      const std::vector<ImuSample> slice =
          SliceImu(d.imu_samples, d.truth[k - 1].t_ns, d.truth[k].t_ns);
      d.imu.push_back(std::make_shared<ImuPreintegration>(
          ImuPreintegration::FromSamples(slice, o.imu_noise, Vector3d::Zero(), Vector3d::Zero())));
    }
  }
  for (int k = 0; k < n; k += o.gnss_every) {
    Eigen::Matrix3d cov =
        Eigen::Vector3d(o.gnss_sigma_h * o.gnss_sigma_h, o.gnss_sigma_h * o.gnss_sigma_h,
                        o.gnss_sigma_v * o.gnss_sigma_v)
            .asDiagonal();
    const Vector3d antenna = d.truth[k].p + d.truth[k].q * o.p_b_a;
    d.gnss.push_back(
        {k, antenna + Gauss3(rng, o.gnss_sigma_h, o.gnss_sigma_h, o.gnss_sigma_v), cov});
  }
  // Loops: key frame j closes to the key frame of the previous lap nearest in phase.
  const double lap_s = 2 * M_PI * o.radius_m / o.speed_mps;
  const int lap_kf = static_cast<int>(std::lround(lap_s / o.keyframe_dt_s));
  const Matrix6d loop_cov = DiagCov(o.loop_sigma_p, o.loop_sigma_theta);
  for (int j = lap_kf + o.loop_every; j < n; j += o.loop_every) {
    const int i = j - lap_kf;
    const SE3 Ti(d.truth[i].q, d.truth[i].p), Tj(d.truth[j].q, d.truth[j].p);
    d.loops.push_back(
        {i, j, Observe(Ti.Inverse() * Tj, rng, o.loop_sigma_p, o.loop_sigma_theta), loop_cov});
  }
  return d;
}

void AddToGraph(const SimulatedDrive& d, int k, KeyFrameGraph& graph) {
  graph.AddKeyFrame(d.initial[k]);
  AddFactorsToGraph(d, k, graph);
}

void AddFactorsToGraph(const SimulatedDrive& d, int k, KeyFrameGraph& graph) {
  if (k == 0) graph.AddPrior(0, d.prior, d.prior_pose_cov, d.prior_speed_bias_cov);
  if (k > 0) {
    const SimulatedDrive::Relative& l = d.lidar[k - 1];
    graph.AddLidarOdometry(l.i, l.j, l.T, l.covariance);
    if (!d.imu.empty()) graph.AddImu(k - 1, k, d.imu[k - 1]);
  }
  const int ge = d.options.gnss_every;
  if (k % ge == 0 && k / ge < static_cast<int>(d.gnss.size())) {
    const SimulatedDrive::Gnss& g = d.gnss[k / ge];
    graph.AddGnss(g.k, g.p_n, g.cov);
  }
  // Loops are sorted by their closing key frame.
  const auto it =
      std::lower_bound(d.loops.begin(), d.loops.end(), k,
                       [](const SimulatedDrive::Relative& l, int j) { return l.j < j; });
  for (auto l = it; l != d.loops.end() && l->j == k; ++l)
    graph.AddLoopClosure(l->i, l->j, {l->T, l->covariance});
}

}  // namespace fusemap
