#include "fusemap/sim/simulate.h"

#include <GeographicLib/LocalCartesian.hpp>
#include <algorithm>
#include <cmath>
#include <limits>
#include <random>

#include "fusemap/core/conventions.h"
#include "fusemap/core/error.h"
#include "fusemap/sim/city.h"
#include "fusemap/sim/pose_file.h"
#include "fusemap/sim/route_world.h"

namespace fusemap::sim {
namespace {

std::mt19937_64 Stream(uint64_t seed, uint32_t tag) {
  std::seed_seq seq{static_cast<uint32_t>(seed), static_cast<uint32_t>(seed >> 32), tag, 0x73696du};
  return std::mt19937_64(seq);
}

constexpr double kDeg = M_PI / 180.0;

// Distance from p to the nearest building (infinite when there is none).
double FacadeDistance(const World& world, const Eigen::Vector3d& p) {
  double best = std::numeric_limits<double>::infinity();
  for (const Primitive& q : world.primitives()) {
    if (q.material != Material::kBuilding) continue;
    best = std::min(best, World::PrimitiveDistance(q, p));
  }
  return best;
}

}  // namespace

int64_t EpochSecondsOfDate(const std::string& date) {
  // Days from 1970-01-01 of a proleptic Gregorian date (H. Hinnant's days_from_civil).
  int y = std::stoi(date.substr(0, 4));
  const unsigned m = static_cast<unsigned>(std::stoi(date.substr(5, 2)));
  const unsigned d = static_cast<unsigned>(std::stoi(date.substr(8, 2)));
  y -= m <= 2 ? 1 : 0;
  const int era = (y >= 0 ? y : y - 399) / 400;
  const unsigned yoe = static_cast<unsigned>(y - era * 400);
  const unsigned doy = (153 * (m > 2 ? m - 3 : m + 9) + 2) / 5 + d - 1;
  const unsigned doe = yoe * 365 + yoe / 4 - yoe / 100 + doy;
  return (static_cast<int64_t>(era) * 146097 + static_cast<int64_t>(doe) - 719468) * 86400;
}

SimulatedScan SimResult::Sweep(size_t k) const {
  const SweepTimes& s = sweeps.at(k);
  // The stamps are on the lidar's clock; the sweep fires at the true time behind them.
  const int64_t offset_ns = SecToNs(config.lidar.time_offset_s);
  return SimulateSweep(*world, *trajectory, T_b_l, lidar, config.lidar,
                       TrajTime(s.t_start_ns - offset_ns), t0_ns, config.seed, k, config.world);
}

SimResult SimulateDrive(const SimConfig& config) {
  config.Validate();
  SimResult res;
  res.config = config;
  res.t0_ns = (EpochSecondsOfDate(config.date) + 12 * 3600) * 1000000000LL;
  const LidarConfig& lc = config.lidar;
  res.T_b_l = SE3(
      QuatFromRpy(lc.rpy_b_l_deg.x() * kDeg, lc.rpy_b_l_deg.y() * kDeg, lc.rpy_b_l_deg.z() * kDeg),
      lc.t_b_l);
  res.lidar = LidarModel::FromConfig(lc, config.seed);

  std::vector<MotionSample> samples;
  if (config.trajectory.from_file.file.empty()) {
    CityDrive city = BuildCityDrive(config);
    samples = std::move(city.samples);
    res.route_length_m = city.route_length_m;
    res.repeated_streets = city.repeated_streets;
    res.world = std::make_shared<World>(std::move(city.world));
  } else {
    samples = ReadTrajectoryFile(config.trajectory.from_file, res.T_b_l);
    for (size_t i = 1; i < samples.size(); ++i) {
      res.route_length_m += (samples[i].p - samples[i - 1].p).norm();
    }
    res.world = std::make_shared<World>(BuildWorldAlongRoute(samples, config));
  }
  auto traj = std::make_shared<Trajectory>(
      Trajectory::Fit(samples, config.trajectory.knot_s, config.trajectory.smoothing));
  // The world origin (and config.origin) is exactly the start pose, as a reader anchoring its
  // local ENU frame at the first packet will have it.
  traj->Shift(-traj->Eval(0.0).p);
  res.trajectory = traj;

  // IMU, true states and wheel speed at every IMU stamp.
  const int64_t imu_period_ns = std::llround(1e9 / config.imu.rate_hz);
  const double dt = static_cast<double>(imu_period_ns) * 1e-9;
  const int64_t n_imu = static_cast<int64_t>(std::floor(traj->t_end() / dt + 1e-9)) + 1;
  std::mt19937_64 imu_rng = Stream(config.seed, 2);
  std::mt19937_64 wheel_rng = Stream(config.seed, 3);
  std::normal_distribution<double> N01(0.0, 1.0);
  const auto randn3 = [&](std::mt19937_64& rng) {
    const double a = N01(rng), b = N01(rng), c = N01(rng);
    return Eigen::Vector3d(a, b, c);
  };
  // The newer streams have their own distributions: a normal_distribution keeps the second
  // value of each pair it draws, so sharing N01 would change the streams above.
  std::normal_distribution<double> N01_fx(0.0, 1.0), N01_mp(0.0, 1.0);
  const auto randn3_fx = [&](std::mt19937_64& rng) {
    const double a = N01_fx(rng), b = N01_fx(rng), c = N01_fx(rng);
    return Eigen::Vector3d(a, b, c);
  };
  const auto randn3_mp = [&](std::mt19937_64& rng) {
    const double a = N01_mp(rng), b = N01_mp(rng), c = N01_mp(rng);
    return Eigen::Vector3d(a, b, c);
  };
  Eigen::Vector3d ba = config.imu.acc_bias_init * randn3(imu_rng);
  Eigen::Vector3d bg = config.imu.gyro_bias_init * randn3(imu_rng);
  const ImuNoise& nz = config.imu.noise;
  const double sa = nz.acc_white / std::sqrt(dt), sg = nz.gyro_white / std::sqrt(dt);
  const double sba = nz.acc_bias_rw * std::sqrt(dt), sbg = nz.gyro_bias_rw * std::sqrt(dt);
  // Scale factors and the Gauss-Markov bias instability from their own stream (the streams
  // above stay the same whether these are on or not); the Gauss-Markov part starts stationary.
  std::mt19937_64 imu_fx_rng = Stream(config.seed, 5);
  const Eigen::Vector3d acc_scale =
      Eigen::Vector3d::Ones() + config.imu.acc_scale_sigma * randn3_fx(imu_fx_rng);
  const Eigen::Vector3d gyro_scale =
      Eigen::Vector3d::Ones() + config.imu.gyro_scale_sigma * randn3_fx(imu_fx_rng);
  const double phi = std::exp(-dt / config.imu.bias_corr_time_s);
  const double gm_step = std::sqrt(1.0 - phi * phi);
  const double gma = config.imu.acc_bias_instability, gmg = config.imu.gyro_bias_instability;
  Eigen::Vector3d ba_gm = gma * randn3_fx(imu_fx_rng);
  Eigen::Vector3d bg_gm = gmg * randn3_fx(imu_fx_rng);
  res.truth.reserve(static_cast<size_t>(n_imu));
  res.imu.reserve(static_cast<size_t>(n_imu));
  for (int64_t k = 0; k < n_imu; ++k) {
    const int64_t t_rel = k * imu_period_ns;
    const BodyState s = traj->Eval(static_cast<double>(t_rel) * 1e-9);
    NavState x;
    x.t_ns = res.t0_ns + t_rel;
    x.p = s.p;
    x.q = s.q;
    x.v = s.v;
    x.ba = ba + ba_gm;
    x.bg = bg + bg_gm;
    res.truth.push_back(x);
    const Eigen::Matrix3d Rt = s.q.toRotationMatrix().transpose();
    ImuSample m;
    m.t_ns = x.t_ns;
    const Eigen::Vector3d f_b = Rt * (s.a - GravityW());
    m.acc = acc_scale.cwiseProduct(f_b) + x.ba + sa * randn3(imu_rng);
    m.gyro = gyro_scale.cwiseProduct(s.omega_b) + x.bg + sg * randn3(imu_rng);
    res.imu.push_back(m);
    ba += sba * randn3(imu_rng);
    bg += sbg * randn3(imu_rng);
    ba_gm = phi * ba_gm + gm_step * gma * randn3_fx(imu_fx_rng);
    bg_gm = phi * bg_gm + gm_step * gmg * randn3_fx(imu_fx_rng);
    const double v_fwd = (Rt * s.v).x();
    res.speed_true.push_back(v_fwd);
    res.wheel.push_back({x.t_ns, (1.0 + config.wheel.scale_error) * v_fwd +
                                     config.wheel.sigma_mps * N01(wheel_rng)});
  }
  const int64_t t_last_ns = (n_imu - 1) * imu_period_ns;

  // GNSS fixes of the antenna, with outages and outliers.
  const GeographicLib::LocalCartesian enu(config.origin.lat_deg, config.origin.lon_deg,
                                          config.origin.alt_m);
  std::mt19937_64 gnss_rng = Stream(config.seed, 4);
  std::uniform_real_distribution<double> U01(0.0, 1.0);
  const int64_t gnss_period_ns = std::llround(1e9 / config.gnss.rate_hz);
  const GnssConfig& gc = config.gnss;
  // Multipath: a unit Gauss-Markov state per axis (own stream, drawn at every epoch).
  std::mt19937_64 multipath_rng = Stream(config.seed, 6);
  const double mp_phi = std::exp(-1.0 / (gc.rate_hz * gc.multipath_tau_s));
  Eigen::Vector3d mp = randn3_mp(multipath_rng);
  for (int64_t t_rel = 0; t_rel <= t_last_ns; t_rel += gnss_period_ns) {
    const double t = static_cast<double>(t_rel) * 1e-9;
    // Draw every stream value first so outages do not shift the later fixes' noise.
    const Eigen::Vector3d n = randn3(gnss_rng);
    const double u_out = U01(gnss_rng), ang = 2.0 * M_PI * U01(gnss_rng);
    if (t_rel > 0) mp = mp_phi * mp + std::sqrt(1.0 - mp_phi * mp_phi) * randn3_mp(multipath_rng);
    bool out = false;
    for (const auto& o : gc.outages) out = out || (t >= o[0] && t <= o[1]);
    if (out) continue;
    const SE3 T = traj->Pose(t);
    SimGnssFix f;
    f.p_w_a_true = T * gc.p_b_a;
    f.p_w_a_measured = f.p_w_a_true + Eigen::Vector3d(gc.sigma_h_m * n.x(), gc.sigma_h_m * n.y(),
                                                      gc.sigma_v_m * n.z());
    // The receiver's stated accuracy includes the multipath it expects near facades.
    double sh = gc.sigma_h_m, sv = gc.sigma_v_m;
    if (gc.multipath_sigma_m > 0.0) {
      const double d = FacadeDistance(*res.world, f.p_w_a_true);
      const double w = std::clamp(1.0 - d / gc.multipath_range_m, 0.0, 1.0);
      const double mh = w * gc.multipath_sigma_m, mv = mh * gc.sigma_v_m / gc.sigma_h_m;
      f.multipath_m = Eigen::Vector3d(mh * mp.x(), mh * mp.y(), mv * mp.z());
      f.p_w_a_measured += f.multipath_m;
      sh = std::hypot(sh, mh);
      sv = std::hypot(sv, mv);
    }
    if (u_out < gc.outlier_prob) {
      f.outlier = true;
      f.p_w_a_measured += gc.outlier_m * Eigen::Vector3d(std::cos(ang), std::sin(ang), 0.0);
    }
    f.fix.t_ns = res.t0_ns + t_rel;
    enu.Reverse(f.p_w_a_measured.x(), f.p_w_a_measured.y(), f.p_w_a_measured.z(), f.fix.lat_deg,
                f.fix.lon_deg, f.fix.alt_m);
    f.fix.cov_enu = Eigen::Vector3d(sh * sh, sh * sh, sv * sv).asDiagonal();
    f.fix.status = 1;
    res.gnss.push_back(f);
  }

  // Lidar sweeps: the first starts 0.1 s in; all end at least 0.05 s before the last IMU stamp.
  if (lc.enabled) {
    const int64_t period_ns = std::llround(1e9 / lc.rate_hz);
    // Stamps on the lidar's clock: true firing times + time_offset_s.
    const int64_t t0 = res.t0_ns + SecToNs(lc.time_offset_s);
    for (int64_t start = 100000000LL; start + period_ns + 50000000LL <= t_last_ns;
         start += period_ns) {
      res.sweeps.push_back({t0 + start, t0 + start + period_ns / 2, t0 + start + period_ns});
    }
  }
  return res;
}

}  // namespace fusemap::sim
