#include "fusemap/sim/simulate.h"

#include <GeographicLib/LocalCartesian.hpp>
#include <algorithm>
#include <cmath>
#include <limits>
#include <random>

#include "fusemap/core/conventions.h"
#include "fusemap/core/error.h"
#include "fusemap/io/kitti_time.h"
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
  // YYYY_MM_DD (checked by SimConfig::Validate) read as the KITTI stamp of its midnight.
  std::string stamp = date + " 00:00:00";
  std::replace(stamp.begin(), stamp.end(), '_', '-');
  return ParseKittiTimestamp(stamp) / 1000000000LL;
}

SimulatedScan SimResult::Sweep(size_t k) const {
  const SweepTimes& s = sweeps.at(k);
  // The stamps are on the lidar's clock; the sweep fires at the true time behind them.
  const int64_t offset_ns = SecToNs(config.lidar.time_offset_s);
  return SimulateSweep(*world, *trajectory, T_b_l, lidar, config.lidar,
                       TrajTime(s.t_start_ns - offset_ns), t0_ns, config.seed, k, config.world);
}

namespace {

// The normal draws of the streams. Each distribution keeps the second value of each pair it
// draws, so it is shared exactly as the streams were laid down: `n01` by the IMU, wheel and GNSS
// noise (in that order), `fx` by the IMU scale factors and Gauss-Markov biases, `mp` by the
// GNSS multipath; a new stream needs a distribution of its own or it changes the ones before it.
struct NormalDraws {
  std::normal_distribution<double> n01{0.0, 1.0}, fx{0.0, 1.0}, mp{0.0, 1.0};

  static Eigen::Vector3d Draw3(std::normal_distribution<double>& d, std::mt19937_64& rng) {
    const double a = d(rng), b = d(rng), c = d(rng);
    return Eigen::Vector3d(a, b, c);
  }
};

// The city drive, or the given pose file with a world built along it; the trajectory is fitted
// to the samples and shifted so that the start pose is the world origin (as a reader anchoring
// its local ENU frame at the first packet will have it).
void BuildRouteAndWorld(const SimConfig& config, SimResult* res) {
  std::vector<MotionSample> samples;
  if (config.trajectory.from_file.file.empty()) {
    CityDrive city = BuildCityDrive(config);
    samples = std::move(city.samples);
    res->route_length_m = city.route_length_m;
    res->repeated_streets = city.repeated_streets;
    res->world = std::make_shared<World>(std::move(city.world));
  } else {
    samples = ReadTrajectoryFile(config.trajectory.from_file, res->T_b_l);
    if (config.trajectory.heading_from_motion) {  // before the world: it is placed by the poses
      samples =
          HeadingFromMotion(samples, config.trajectory.knot_s, config.trajectory.path_smoothing);
    }
    for (size_t i = 1; i < samples.size(); ++i) {
      res->route_length_m += (samples[i].p - samples[i - 1].p).norm();
    }
    res->world = std::make_shared<World>(BuildWorldAlongRoute(samples, config));
  }
  auto traj = std::make_shared<Trajectory>(
      Trajectory::Fit(samples, config.trajectory.knot_s, config.trajectory.smoothing));
  traj->Shift(-traj->Eval(0.0).p);
  res->trajectory = traj;
}

// IMU, true states and wheel speed at every IMU stamp; returns the last stamp after t0.
int64_t SimulateImuAndWheel(const SimConfig& config, NormalDraws& draws, SimResult* res) {
  const Trajectory& traj = *res->trajectory;
  const int64_t imu_period_ns = std::llround(1e9 / config.imu.rate_hz);
  const double dt = static_cast<double>(imu_period_ns) * 1e-9;
  const int64_t n_imu = static_cast<int64_t>(std::floor(traj.t_end() / dt + 1e-9)) + 1;
  std::mt19937_64 imu_rng = Stream(config.seed, 2);
  std::mt19937_64 wheel_rng = Stream(config.seed, 3);
  const auto randn3 = [&](std::mt19937_64& rng) { return NormalDraws::Draw3(draws.n01, rng); };
  const auto randn3_fx = [&](std::mt19937_64& rng) { return NormalDraws::Draw3(draws.fx, rng); };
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
  res->truth.reserve(static_cast<size_t>(n_imu));
  res->imu.reserve(static_cast<size_t>(n_imu));
  for (int64_t k = 0; k < n_imu; ++k) {
    const int64_t t_rel = k * imu_period_ns;
    const BodyState s = traj.Eval(static_cast<double>(t_rel) * 1e-9);
    NavState x;
    x.t_ns = res->t0_ns + t_rel;
    x.p = s.p;
    x.q = s.q;
    x.v = s.v;
    x.ba = ba + ba_gm;
    x.bg = bg + bg_gm;
    res->truth.push_back(x);
    const Eigen::Matrix3d Rt = s.q.toRotationMatrix().transpose();
    ImuSample m;
    m.t_ns = x.t_ns;
    const Eigen::Vector3d f_b = Rt * (s.a - GravityW());
    m.acc = acc_scale.cwiseProduct(f_b) + x.ba + sa * randn3(imu_rng);
    m.gyro = gyro_scale.cwiseProduct(s.omega_b) + x.bg + sg * randn3(imu_rng);
    res->imu.push_back(m);
    ba += sba * randn3(imu_rng);
    bg += sbg * randn3(imu_rng);
    ba_gm = phi * ba_gm + gm_step * gma * randn3_fx(imu_fx_rng);
    bg_gm = phi * bg_gm + gm_step * gmg * randn3_fx(imu_fx_rng);
    const double v_fwd = (Rt * s.v).x();
    res->speed_true.push_back(v_fwd);
    res->wheel.push_back({x.t_ns, (1.0 + config.wheel.scale_error) * v_fwd +
                                      config.wheel.sigma_mps * draws.n01(wheel_rng)});
  }
  return (n_imu - 1) * imu_period_ns;
}

// One fix of the antenna at t: white noise n, the multipath state mp scaled by the nearness of
// a facade (and added to the stated accuracy), an outlier when u_out < outlier_prob.
SimGnssFix GnssFixAt(const SimConfig& config, const SimResult& res, double t,
                     const Eigen::Vector3d& n, const Eigen::Vector3d& mp, double u_out,
                     double ang) {
  const GnssConfig& gc = config.gnss;
  const SE3 T = res.trajectory->Pose(t);
  SimGnssFix f;
  f.p_w_a_true = T * gc.p_b_a;
  f.p_w_a_measured = f.p_w_a_true + Eigen::Vector3d(gc.sigma_h_m * n.x(), gc.sigma_h_m * n.y(),
                                                    gc.sigma_v_m * n.z());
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
  f.fix.cov_enu = Eigen::Vector3d(sh * sh, sh * sh, sv * sv).asDiagonal();
  f.fix.status = 1;
  return f;
}

// GNSS fixes of the antenna up to the last IMU stamp, with outages and outliers.
void SimulateGnss(const SimConfig& config, int64_t t_last_ns, NormalDraws& draws, SimResult* res) {
  const GeographicLib::LocalCartesian enu(config.origin.lat_deg, config.origin.lon_deg,
                                          config.origin.alt_m);
  std::mt19937_64 gnss_rng = Stream(config.seed, 4);
  std::uniform_real_distribution<double> U01(0.0, 1.0);
  const int64_t gnss_period_ns = std::llround(1e9 / config.gnss.rate_hz);
  const GnssConfig& gc = config.gnss;
  // Multipath: a unit Gauss-Markov state per axis (own stream, drawn at every epoch).
  std::mt19937_64 multipath_rng = Stream(config.seed, 6);
  const double mp_phi = std::exp(-1.0 / (gc.rate_hz * gc.multipath_tau_s));
  Eigen::Vector3d mp = NormalDraws::Draw3(draws.mp, multipath_rng);
  for (int64_t t_rel = 0; t_rel <= t_last_ns; t_rel += gnss_period_ns) {
    const double t = static_cast<double>(t_rel) * 1e-9;
    // Draw every stream value first so outages do not shift the later fixes' noise.
    const Eigen::Vector3d n = NormalDraws::Draw3(draws.n01, gnss_rng);
    const double u_out = U01(gnss_rng), ang = 2.0 * M_PI * U01(gnss_rng);
    if (t_rel > 0) {
      mp = mp_phi * mp +
           std::sqrt(1.0 - mp_phi * mp_phi) * NormalDraws::Draw3(draws.mp, multipath_rng);
    }
    bool out = false;
    for (const auto& o : gc.outages) out = out || (t >= o[0] && t <= o[1]);
    if (out) continue;
    SimGnssFix f = GnssFixAt(config, *res, t, n, mp, u_out, ang);
    f.fix.t_ns = res->t0_ns + t_rel;
    enu.Reverse(f.p_w_a_measured.x(), f.p_w_a_measured.y(), f.p_w_a_measured.z(), f.fix.lat_deg,
                f.fix.lon_deg, f.fix.alt_m);
    res->gnss.push_back(f);
  }
}

// Lidar sweeps: the first starts 0.1 s in; all end at least 0.05 s before the last IMU stamp.
void AddSweeps(const LidarConfig& lc, int64_t t_last_ns, SimResult* res) {
  if (!lc.enabled) return;
  const int64_t period_ns = std::llround(1e9 / lc.rate_hz);
  // Stamps on the lidar's clock: true firing times + time_offset_s.
  const int64_t t0 = res->t0_ns + SecToNs(lc.time_offset_s);
  for (int64_t start = 100000000LL; start + period_ns + 50000000LL <= t_last_ns;
       start += period_ns) {
    res->sweeps.push_back({t0 + start, t0 + start + period_ns / 2, t0 + start + period_ns});
  }
}

}  // namespace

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
  BuildRouteAndWorld(config, &res);
  NormalDraws draws;
  const int64_t t_last_ns = SimulateImuAndWheel(config, draws, &res);
  SimulateGnss(config, t_last_ns, draws, &res);
  AddSweeps(lc, t_last_ns, &res);
  return res;
}

}  // namespace fusemap::sim
