#include "fusemap/pipeline/config.h"

#include <yaml-cpp/yaml.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <limits>
#include <set>
#include <sstream>

#include "fusemap/core/error.h"
#include "fusemap/core/yaml_document.h"

namespace fusemap::pipeline {
namespace {

constexpr double kTiny = 1e-12;  // lower bound of "strictly positive"

// Every field once, in file order: the visitor parses, validates or writes it. It stays one long
// list on purpose: it is the single place that names each field, and its order is the file's.
template <class Config, class Visitor>
// NOLINTNEXTLINE(readability-function-size)
void VisitFields(Config& c, Visitor& v) {
  v("input.max_scans", c.input.max_scans, 0, 100000000);
  v("input.topic_imu", c.input.topic_imu);
  v("input.topic_lidar", c.input.topic_lidar);
  v("input.topic_gnss", c.input.topic_gnss);
  v("input.topic_wheel", c.input.topic_wheel);
  v("input.reference_inputs", c.input.reference_inputs);
  v("extrinsics.override_T_b_l", c.extrinsics.override_T_b_l);
  v("extrinsics.t_b_l", c.extrinsics.t_b_l, -100.0, 100.0);
  v("extrinsics.rpy_b_l_deg", c.extrinsics.rpy_b_l_deg, -360.0, 360.0);
  v("lidar.elevation_offset_deg", c.lidar.elevation_offset_deg, -2.0, 2.0);
  v("lidar.estimate_elevation_offset", c.lidar.estimate_elevation_offset);
  v("lidar.time_offset_s", c.lidar.time_offset_s, -0.1, 0.1);
  v("lidar.estimate_time_offset", c.lidar.estimate_time_offset);
  v("lidar.time_offset_scans", c.lidar.time_offset_scans, 50, 100000);
  v("odometry.deskew", c.odometry.deskew);
  v("odometry.use_imu_rotation", c.odometry.use_imu_rotation);
  v("odometry.use_imu_for_deskew", c.odometry.use_imu_for_deskew);
  v("odometry.deskew_iterations", c.odometry.deskew_iterations, 0, 3);
  v("odometry.estimate_gyro_bias", c.odometry.estimate_gyro_bias);
  v("odometry.min_range_m", c.odometry.min_range_m, 0.0, 1000.0);
  v("odometry.max_range_m", c.odometry.max_range_m, kTiny, 1000.0);
  v("odometry.map_voxel_m", c.odometry.map_voxel_m, 0.01, 100.0);
  v("odometry.source_voxel_m", c.odometry.source_voxel_m, 0.01, 100.0);
  v("odometry.keyframe_voxel_m", c.odometry.keyframe_voxel_m, 0.01, 100.0);
  v("odometry.keyframe_distance_m", c.odometry.keyframe_distance_m, kTiny, 1000.0);
  v("odometry.keyframe_angle_deg", c.odometry.keyframe_angle_deg, kTiny, 180.0);
  v("odometry.local_map_keyframes", c.odometry.local_map_keyframes, 1, 10000);
  v("odometry.max_jump_translation_m", c.odometry.max_jump_translation_m, kTiny, 1e4);
  v("odometry.max_jump_rotation_deg", c.odometry.max_jump_rotation_deg, kTiny, 180.0);
  v("odometry.min_points", c.odometry.min_points, 1, 100000000);
  v("odometry.initial_threshold_m", c.odometry.initial_threshold_m, kTiny, 100.0);
  v("odometry.min_threshold_m", c.odometry.min_threshold_m, 0.0, 100.0);
  v("odometry.adapt_to_scan", c.odometry.adapt_to_scan);
  v("odometry.retry", c.odometry.retry);
  v("odometry.max_failures_before_reset", c.odometry.max_failures_before_reset, 0, 1000000);
  v("odometry.degeneracy_threshold", c.odometry.degeneracy_threshold, 0.0, 1.0);
  v("odometry.rotation_first_distance_m", c.odometry.rotation_first_distance_m, 0.0, 100.0);
  v("odometry.rotation_first_max_step_m", c.odometry.rotation_first_max_step_m, 0.0, 1000.0);
  v("odometry.place_by_prior", c.odometry.place_by_prior);
  v("factors.prior", c.factors.prior);
  v("factors.lidar", c.factors.lidar);
  v("factors.gnss", c.factors.gnss);
  v("factors.imu", c.factors.imu);
  v("factors.loop", c.factors.loop);
  v("factors.wheel", c.factors.wheel);
  v("factors.odometry", c.factors.odometry);
  v("noise.acc_white", c.noise.imu.acc_white, kTiny, 100.0);
  v("noise.gyro_white", c.noise.imu.gyro_white, kTiny, 100.0);
  v("noise.acc_bias_rw", c.noise.imu.acc_bias_rw, kTiny, 100.0);
  v("noise.gyro_bias_rw", c.noise.imu.gyro_bias_rw, kTiny, 100.0);
  v("noise.acc_white_xyz", c.noise.imu.acc_white_xyz, 0.0, 100.0);
  v("noise.gyro_white_xyz", c.noise.imu.gyro_white_xyz, 0.0, 100.0);
  v("noise.acc_scale_sigma", c.noise.imu.acc_scale_sigma, 0.0, kMaxScaleSigma);
  v("noise.gyro_scale_sigma", c.noise.imu.gyro_scale_sigma, 0.0, kMaxScaleSigma);
  v("noise.lidar_covariance_scale", c.noise.lidar_covariance_scale, kTiny, 1e12);
  v("noise.calibrate_lidar", c.noise.calibrate_lidar);
  v("noise.gate_effective_dimension", c.noise.gate_effective_dimension);
  v("noise.calibrate_lidar_axes", c.noise.calibrate_lidar_axes);
  v("noise.calibrate_wheel_noise", c.noise.calibrate_wheel_noise);
  v("noise.wheel_loss", c.noise.wheel_loss);
  v("noise.wheel_loss_scale", c.noise.wheel_loss_scale, kTiny, 1e6);
  v("noise.lidar_jitter_share", c.noise.lidar_jitter_share, 0.0, 0.99);
  v("noise.lidar_jitter_share_xyz", c.noise.lidar_jitter_share_xyz, 0.0, 0.99);
  v("noise.lidar_jitter_share_rxyz", c.noise.lidar_jitter_share_rxyz, 0.0, 0.99);
  v("noise.calibrate_imu_wheel", c.noise.calibrate_imu_wheel);
  v("noise.calibration_rounds", c.noise.calibration_rounds, 1, 20);
  v("noise.calibration_min_factors", c.noise.calibration_min_factors, 1, 1000000);
  v("noise.prior_position_sigma_m", c.noise.prior_position_sigma_m, kTiny, 1e6);
  v("noise.prior_rotation_sigma_deg", c.noise.prior_rotation_sigma_deg, kTiny, 180.0);
  v("noise.prior_speed_sigma_mps", c.noise.prior_speed_sigma_mps, kTiny, 1e3);
  v("noise.prior_acc_bias_sigma", c.noise.prior_acc_bias_sigma, kTiny, 100.0);
  v("noise.prior_gyro_bias_sigma", c.noise.prior_gyro_bias_sigma, kTiny, 10.0);
  v("noise.wheel_speed", c.noise.wheel_speed, kTiny, 100.0);
  v("noise.wheel_lateral", c.noise.wheel_lateral, kTiny, 100.0);
  v("noise.wheel_vertical", c.noise.wheel_vertical, kTiny, 100.0);
  v("noise.wheel_estimate_scale", c.noise.wheel_estimate_scale);
  v("noise.from_log", c.noise.from_log);
  v("noise.from_rest", c.noise.from_rest);
  v("backend.optimize_every", c.backend.optimize_every, 1, 1000000);
  v("backend.max_iterations", c.backend.max_iterations, 1, 10000);
  v("backend.window_keyframes", c.backend.window_keyframes, 0, 100000000);
  v("backend.global_every_keyframes", c.backend.global_every_keyframes, 1, 100000000);
  v("backend.global_growth", c.backend.global_growth, 0.0, 100.0);
  v("backend.global_loop_error_m", c.backend.global_loop_error_m, 0.0, 1e6);
  v("backend.threaded", c.backend.threaded);
  v("loop.search_radius_m", c.loop.search_radius_m, kTiny, 1000.0);
  v("loop.min_path_separation_m", c.loop.min_path_separation_m, 0.0, 1e6);
  v("loop.use_scan_context", c.loop.use_scan_context);
  v("loop.min_interval_m", c.loop.min_interval_m, 0.0, 1e6);
  v("loop.loss", c.loop.loss);
  v("gnss.source", c.gnss.source);
  v("gnss.rate_hz", c.gnss.rate_hz, kTiny, 1000.0);
  v("gnss.sigma_h_m", c.gnss.sigma_h_m, kTiny, 1000.0);
  v("gnss.sigma_v_m", c.gnss.sigma_v_m, kTiny, 1000.0);
  v("gnss.seed", c.gnss.seed);
  v("gnss.use_until_s", c.gnss.use_until_s, 0.0, 1e9);
  v("gnss.loss", c.gnss.loss);
  v("gnss.loss_scale", c.gnss.loss_scale, kTiny, 1e6);
  v("gnss.correlation_time_s", c.gnss.correlation_time_s, 0.0, 1e5);
  v("gnss.correlated_fraction", c.gnss.correlated_fraction, 0.0, 0.99);
  v("gnss.calibrate_noise", c.gnss.calibrate_noise);
  v("gnss.calibration_min_fixes", c.gnss.calibration_min_fixes, 10, 1000000);
  v("map.voxel_m", c.map.voxel_m, 0.01, 100.0);
  v("map.tiled", c.map.tiled);
  v("map.tile_size_m", c.map.tile_size_m, 1.0, 100000.0);
  v("map.overview_voxel_m", c.map.overview_voxel_m, 0.01, 100.0);
  v("map.cloud_memory_mib", c.map.cloud_memory_mib, 1.0, 1e6);
  v("odometry_prior.sigma_translation_m", c.odometry_prior.sigma_translation_m, kTiny, 1e6);
  v("odometry_prior.sigma_rotation_deg", c.odometry_prior.sigma_rotation_deg, kTiny, 180.0);
  v("odometry_prior.lidar_spread", c.odometry_prior.lidar_spread);
  v("motion.keyframe_distance_m", c.motion.keyframe_distance_m, kTiny, 1e4);
  v("motion.keyframe_interval_s", c.motion.keyframe_interval_s, 0.05, 1e4);
}

std::string Section(const std::string& path) { return path.substr(0, path.find('.')); }
std::string Key(const std::string& path) { return path.substr(path.find('.') + 1); }

template <class T>
std::string Str(const T& x) {
  std::ostringstream s;
  s << std::setprecision(17) << x;
  return s.str();
}

struct Checker {
  void Range(const std::string& f, double x, double lo, double hi) const {
    if (!std::isfinite(x) || x < lo || x > hi) {
      const std::string range =
          lo == kTiny ? "(0, " + Str(hi) + "]" : "[" + Str(lo) + ", " + Str(hi) + "]";
      throw ConfigError(f, "value " + Str(x) + " out of range " + range);
    }
  }
  void operator()(const std::string& f, const double& x, double lo, double hi) const {
    Range(f, x, lo, hi);
  }
  void operator()(const std::string& f, const int& x, int lo, int hi) const {
    if (x < lo || x > hi) {
      throw ConfigError(f, "value " + Str(x) + " out of range [" + Str(lo) + ", " + Str(hi) + "]");
    }
  }
  void operator()(const std::string& f, const Eigen::Vector3d& x, double lo, double hi) const {
    for (int i = 0; i < 3; ++i) Range(f + "[" + std::to_string(i) + "]", x[i], lo, hi);
  }
  void operator()(const std::string&, const bool&) const {}
  void operator()(const std::string&, const uint64_t&) const {}
  void operator()(const std::string&, const std::string&) const {}  // topics: empty = not read
};

struct Parser {
  const YAML::Node& root;
  std::set<std::string> known;
  Checker check;

  // The node of `path`, or false when the key is absent (a null value counts as present).
  bool Find(const std::string& path, YAML::Node* out) {
    known.insert(path);
    const YAML::Node section = root[Section(path)];
    if (!section || !section.IsMap()) return false;
    const YAML::Node n = section[Key(path)];
    if (!n) return false;
    *out = n;
    return true;
  }
  template <class T>
  void Read(const std::string& path, T& x, const char* type) {
    YAML::Node n;
    if (!Find(path, &n)) return;
    try {
      x = n.as<T>();
    } catch (const YAML::Exception&) {
      throw ConfigError(path, std::string("expected ") + type + ", got '" + YAML::Dump(n) + "'");
    }
  }
  void operator()(const std::string& f, double& x, double lo, double hi) {
    Read(f, x, "a number");
    check(f, x, lo, hi);
  }
  void operator()(const std::string& f, int& x, int lo, int hi) {
    Read(f, x, "an integer");
    check(f, x, lo, hi);
  }
  void operator()(const std::string& f, bool& x) { Read(f, x, "true or false"); }
  void operator()(const std::string& f, uint64_t& x) { Read(f, x, "a non-negative integer"); }
  void operator()(const std::string& f, std::string& x) {
    Read(f, x, "a string");
    check(f, x);
  }
  void operator()(const std::string& f, Eigen::Vector3d& x, double lo, double hi) {
    YAML::Node n;
    if (!Find(f, &n)) return;
    if (!n.IsSequence() || n.size() != 3) throw ConfigError(f, "expected a list of 3 numbers");
    for (size_t i = 0; i < 3; ++i) {
      try {
        x[static_cast<int>(i)] = n[i].as<double>();
      } catch (const YAML::Exception&) {
        throw ConfigError(f + "[" + std::to_string(i) + "]", "expected a number");
      }
    }
    check(f, x, lo, hi);
  }
};

struct Writer {
  std::ostringstream out;
  std::string section;
  void Line(const std::string& f, const std::string& value) {
    if (Section(f) != section) {
      section = Section(f);
      out << section << ":\n";
    }
    out << "  " << Key(f) << ": " << value << "\n";
  }
  void operator()(const std::string& f, const double& x, double, double) { Line(f, Str(x)); }
  void operator()(const std::string& f, const int& x, int, int) { Line(f, Str(x)); }
  void operator()(const std::string& f, const bool& x) { Line(f, x ? "true" : "false"); }
  void operator()(const std::string& f, const uint64_t& x) { Line(f, Str(x)); }
  void operator()(const std::string& f, const std::string& x) {
    YAML::Emitter e;
    e << YAML::DoubleQuoted << x;
    Line(f, e.c_str());
  }
  void operator()(const std::string& f, const Eigen::Vector3d& x, double, double) {
    Line(f, "[" + Str(x[0]) + ", " + Str(x[1]) + ", " + Str(x[2]) + "]");
  }
};

}  // namespace

Eigen::Matrix<double, 6, 1> NoiseConfig::LidarJitterShares() const {
  Eigen::Matrix<double, 6, 1> f;
  f << lidar_jitter_share_xyz, lidar_jitter_share_rxyz;
  if (f.isZero()) f.setConstant(lidar_jitter_share);
  return f;
}

void PipelineConfig::Validate() const {
  Checker c;
  VisitFields(*this, c);
  noise.imu.Validate("noise");
  const bool per_axis =
      !noise.lidar_jitter_share_xyz.isZero() || !noise.lidar_jitter_share_rxyz.isZero();
  if (per_axis && noise.lidar_jitter_share != 0.0) {
    throw ConfigError("noise.lidar_jitter_share",
                      "must be 0 when noise.lidar_jitter_share_xyz or _rxyz give the shares per "
                      "axis, got " +
                          Str(noise.lidar_jitter_share));
  }
  if (per_axis) {
    const std::pair<const char*, const Eigen::Vector3d&> shares[] = {
        {"noise.lidar_jitter_share_xyz", noise.lidar_jitter_share_xyz},
        {"noise.lidar_jitter_share_rxyz", noise.lidar_jitter_share_rxyz}};
    for (const auto& [key, f] : shares) {
      if (f.minCoeff() < 0.01) {
        throw ConfigError(key,
                          "each share must be 0.01 .. 0.99 when the shares are given per "
                          "axis (a key frame's error needs a prior on every axis), got " +
                              Str(f.minCoeff()));
      }
    }
  }
  if (gnss.source != "auto" && gnss.source != "log" && gnss.source != "truth") {
    throw ConfigError("gnss.source",
                      "expected \"auto\", \"log\" or \"truth\", got \"" + gnss.source + "\"");
  }
  if (!input.reference_inputs && gnss.source == "truth") {
    throw ConfigError("input.reference_inputs",
                      "false, but gnss.source is \"truth\" (GNSS from the ground truth); set "
                      "gnss.source to \"auto\" or \"log\"");
  }
  if (loop.loss != "cauchy" && loop.loss != "gnc" && loop.loss != "huber" && loop.loss != "none") {
    throw ConfigError("loop.loss", "expected \"cauchy\", \"gnc\", \"huber\" or \"none\", got \"" +
                                       loop.loss + "\"");
  }
  if (noise.wheel_loss != "huber" && noise.wheel_loss != "none") {
    throw ConfigError("noise.wheel_loss",
                      "expected \"huber\" or \"none\", got \"" + noise.wheel_loss + "\"");
  }
  if (gnss.loss != "huber" && gnss.loss != "cauchy" && gnss.loss != "none") {
    throw ConfigError("gnss.loss",
                      "expected \"huber\", \"cauchy\" or \"none\", got \"" + gnss.loss + "\"");
  }
  const double per_tile = map.tile_size_m / map.overview_voxel_m;
  if (std::abs(per_tile - std::round(per_tile)) > 1e-6 * per_tile) {
    throw ConfigError("map.tile_size_m", "must be a whole multiple of map.overview_voxel_m (" +
                                             Str(map.overview_voxel_m) + "), got " +
                                             Str(map.tile_size_m));
  }
  if (lidar.estimate_elevation_offset && lidar.elevation_offset_deg != 0.0) {
    throw ConfigError("lidar.elevation_offset_deg",
                      "must be 0 with lidar.estimate_elevation_offset (the estimate replaces it), "
                      "got " +
                          Str(lidar.elevation_offset_deg));
  }
  if (odometry.min_threshold_m > odometry.initial_threshold_m) {
    throw ConfigError("odometry.min_threshold_m", "must not exceed odometry.initial_threshold_m (" +
                                                      Str(odometry.initial_threshold_m) + ")");
  }
  if (odometry.max_range_m <= odometry.min_range_m) {
    throw ConfigError("odometry.max_range_m",
                      "must exceed odometry.min_range_m (" + Str(odometry.min_range_m) + ")");
  }
}

PipelineConfig ParsePipelineConfig(const std::string& yaml_text) {
  const YAML::Node root = LoadOneYamlDocument(yaml_text);
  PipelineConfig config;
  if (!root || root.IsNull()) return config;
  if (!root.IsMap()) throw ConfigError("<yaml>", "the top level must be a map of sections");
  Parser p{root, {}, {}};
  VisitFields(config, p);
  std::set<std::string> sections;
  for (const std::string& k : p.known) sections.insert(Section(k));
  for (const auto& s : root) {
    const std::string name = s.first.IsScalar() ? s.first.Scalar() : YAML::Dump(s.first);
    if (!sections.count(name)) throw ConfigError(name, "unknown section");
    if (!s.second.IsMap()) throw ConfigError(name, "expected a map of keys");
    for (const auto& k : s.second) {
      const std::string path =
          name + "." + (k.first.IsScalar() ? k.first.Scalar() : YAML::Dump(k.first));
      if (!p.known.count(path)) throw ConfigError(path, "unknown key");
    }
  }
  config.Validate();
  return config;
}

PipelineConfig LoadPipelineConfig(const std::string& path) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) {
    throw InputError(path, 0,
                     std::filesystem::is_directory(path, ec)
                         ? "is a folder, not a configuration file"
                         : "cannot read the configuration file (no such file)");
  }
  std::ifstream in(path);
  if (!in) throw InputError(path, 0, "cannot read the configuration file");
  std::stringstream s;
  s << in.rdbuf();
  return ParsePipelineConfig(s.str());
}

std::string PipelineConfigToYaml(const PipelineConfig& config) {
  Writer w;
  VisitFields(config, w);
  return w.out.str();
}

}  // namespace fusemap::pipeline
