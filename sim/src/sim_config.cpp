#include "fusemap/sim/sim_config.h"

#include <yaml-cpp/yaml.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <set>
#include <sstream>

#include "fusemap/core/error.h"
#include "fusemap/core/yaml_document.h"

namespace fusemap::sim {
namespace {

// Reads one YAML map, remembering which keys were used so that the rest can be reported.
class MapReader {
 public:
  MapReader(const YAML::Node& node, std::string path) : node_(node), path_(std::move(path)) {
    if (node_ && !node_.IsNull() && !node_.IsMap()) {
      throw ConfigError(path_.empty() ? "<root>" : path_, "expected a map of keys");
    }
  }
  ~MapReader() = default;

  std::string Field(const std::string& key) const { return path_.empty() ? key : path_ + "." + key; }

  template <typename T>
  void Get(const std::string& key, T* value) {
    used_.insert(key);
    if (!node_ || node_.IsNull() || !node_[key]) return;
    const YAML::Node v = node_[key];
    if (!v.IsScalar()) throw ConfigError(Field(key), "expected a single value");
    try {
      *value = v.as<T>();
    } catch (const YAML::Exception&) {
      throw ConfigError(Field(key), "cannot read '" + v.Scalar() + "' as " + TypeName<T>());
    }
  }

  void GetVec3(const std::string& key, Eigen::Vector3d* value) {
    used_.insert(key);
    if (!node_ || node_.IsNull() || !node_[key]) return;
    const YAML::Node v = node_[key];
    if (!v.IsSequence() || v.size() != 3) throw ConfigError(Field(key), "expected [x, y, z]");
    for (int i = 0; i < 3; ++i) {
      try {
        (*value)[i] = v[i].as<double>();
      } catch (const YAML::Exception&) {
        throw ConfigError(Field(key), "cannot read element " + std::to_string(i) + " as a number");
      }
    }
  }

  void GetIntervals(const std::string& key, std::vector<std::array<double, 2>>* value) {
    used_.insert(key);
    if (!node_ || node_.IsNull() || !node_[key]) return;
    const YAML::Node v = node_[key];
    if (!v.IsSequence()) throw ConfigError(Field(key), "expected a list of [start, end] pairs");
    value->clear();
    for (size_t i = 0; i < v.size(); ++i) {
      if (!v[i].IsSequence() || v[i].size() != 2) {
        throw ConfigError(Field(key), "entry " + std::to_string(i) + " is not a [start, end] pair");
      }
      try {
        value->push_back({v[i][0].as<double>(), v[i][1].as<double>()});
      } catch (const YAML::Exception&) {
        throw ConfigError(Field(key), "entry " + std::to_string(i) + " is not numeric");
      }
    }
  }

  MapReader Child(const std::string& key) {
    used_.insert(key);
    return MapReader(node_ && node_.IsMap() ? node_[key] : YAML::Node(), Field(key));
  }

  /// Throws on the first key that was not asked for.
  void Finish() const {
    if (!node_ || !node_.IsMap()) return;
    for (const auto& kv : node_) {
      const std::string k = kv.first.IsScalar() ? kv.first.Scalar() : YAML::Dump(kv.first);
      if (!used_.count(k)) throw ConfigError(Field(k), "unknown key");
    }
  }

 private:
  template <typename T>
  static const char* TypeName() {
    if constexpr (std::is_same_v<T, bool>) return "true/false";
    if constexpr (std::is_integral_v<T>) return "an integer";
    if constexpr (std::is_floating_point_v<T>) return "a number";
    return "a string";
  }

  YAML::Node node_;
  std::string path_;
  std::set<std::string> used_;
};

std::string Num(double v) {
  std::ostringstream os;
  os << std::setprecision(10) << v;
  return os.str();
}

void Range(const std::string& field, double v, double lo, double hi, bool lo_open = false) {
  const bool ok = std::isfinite(v) && (lo_open ? v > lo : v >= lo) && v <= hi;
  if (!ok) {
    throw ConfigError(field, "must be in " + std::string(lo_open ? "(" : "[") + Num(lo) + ", " +
                                 Num(hi) + "], got " + Num(v));
  }
}

}  // namespace

void SimConfig::Validate() const {
  if (date.size() != 10 || date[4] != '_' || date[7] != '_') {
    throw ConfigError("date", "expected YYYY_MM_DD, got '" + date + "'");
  }
  for (int i : {0, 1, 2, 3, 5, 6, 8, 9}) {
    if (!std::isdigit(static_cast<unsigned char>(date[static_cast<size_t>(i)]))) {
      throw ConfigError("date", "expected YYYY_MM_DD, got '" + date + "'");
    }
  }
  const int year = std::stoi(date.substr(0, 4)), month = std::stoi(date.substr(5, 2)),
            day = std::stoi(date.substr(8, 2));
  if (year < 1970 || year > 2200 || month < 1 || month > 12 || day < 1 || day > 28) {
    throw ConfigError("date", "year 1970-2200, month 1-12, day 1-28 expected, got '" + date + "'");
  }
  Range("drive", drive, 0, 9999);

  const CityConfig& c = city;
  Range("city.length_m", c.length_m, 50.0, 100000.0);
  Range("city.block_m", c.block_m, 40.0, 500.0);
  Range("city.grid_blocks", c.grid_blocks, 1, 20);
  Range("city.corner_radius_m", c.corner_radius_m, 2.0, 0.25 * c.block_m);
  Range("city.lane_offset_m", c.lane_offset_m, 0.0, 3.0);
  if (c.lane_offset_m >= 0.8 * c.corner_radius_m) {
    throw ConfigError("city.lane_offset_m", "must be below 0.8 * city.corner_radius_m, got " +
                                                Num(c.lane_offset_m));
  }
  Range("city.max_speed_mps", c.max_speed_mps, 0.5, 40.0);
  Range("city.corner_lat_acc", c.corner_lat_acc, 0.1, 8.0);
  Range("city.max_accel", c.max_accel, 0.1, 5.0);
  Range("city.max_decel", c.max_decel, 0.1, 8.0);
  Range("city.stationary_start_s", c.stationary_start_s, 0.0, 600.0);
  Range("city.stationary_end_s", c.stationary_end_s, 0.0, 600.0);
  Range("city.terrain_amplitude_m", c.terrain_amplitude_m, 0.0, 50.0);
  Range("city.terrain_wavelength_m", c.terrain_wavelength_m, 100.0, 1e5);
  if (2.0 * M_PI * c.terrain_amplitude_m / c.terrain_wavelength_m > 0.12) {
    throw ConfigError("city.terrain_amplitude_m",
                      "slope 2 pi amplitude / wavelength must stay <= 0.12, got " +
                          Num(2.0 * M_PI * c.terrain_amplitude_m / c.terrain_wavelength_m));
  }
  Range("city.imu_height_m", c.imu_height_m, 0.0, 5.0);

  Range("trajectory.knot_s", trajectory.knot_s, 0.02, 5.0);
  Range("trajectory.smoothing", trajectory.smoothing, 0.0, 1e6);
  const std::string& f = trajectory.from_file.format;
  if (f != "tum" && f != "kitti-poses" && f != "oxts") {
    throw ConfigError("trajectory.format", "must be tum, kitti-poses or oxts, got '" + f + "'");
  }
  Range("trajectory.max_duration_s", trajectory.from_file.max_duration_s, 0.0, 1e6);

  Range("imu.rate_hz", imu.rate_hz, 10.0, 2000.0);
  Range("imu.acc_white", imu.noise.acc_white, 0.0, 10.0);
  Range("imu.gyro_white", imu.noise.gyro_white, 0.0, 1.0);
  Range("imu.acc_bias_rw", imu.noise.acc_bias_rw, 0.0, 10.0);
  Range("imu.gyro_bias_rw", imu.noise.gyro_bias_rw, 0.0, 1.0);
  Range("imu.acc_bias_init", imu.acc_bias_init, 0.0, 5.0);
  Range("imu.gyro_bias_init", imu.gyro_bias_init, 0.0, 0.5);

  Range("gnss.rate_hz", gnss.rate_hz, 0.0, std::min(100.0, imu.rate_hz), true);
  Range("gnss.sigma_h_m", gnss.sigma_h_m, 0.001, 100.0);
  Range("gnss.sigma_v_m", gnss.sigma_v_m, 0.001, 100.0);
  for (size_t i = 0; i < gnss.outages.size(); ++i) {
    const auto& o = gnss.outages[i];
    if (!(o[0] >= 0.0) || !(o[1] > o[0]) || !std::isfinite(o[1])) {
      throw ConfigError("gnss.outages", "entry " + std::to_string(i) + " must be 0 <= start < end, got [" +
                                            Num(o[0]) + ", " + Num(o[1]) + "]");
    }
  }
  Range("gnss.outlier_prob", gnss.outlier_prob, 0.0, 1.0);
  Range("gnss.outlier_m", gnss.outlier_m, 0.0, 1000.0);
  if (!gnss.p_b_a.allFinite() || gnss.p_b_a.norm() > 10.0) {
    throw ConfigError("gnss.p_b_a", "must be finite and within 10 m of the IMU");
  }

  Range("wheel.sigma_mps", wheel.sigma_mps, 0.0, 5.0);
  Range("wheel.scale_error", wheel.scale_error, -0.5, 0.5);

  Range("lidar.rate_hz", lidar.rate_hz, 1.0, std::min(50.0, imu.rate_hz));
  Range("lidar.beams", lidar.beams, 1, 64);
  Range("lidar.azimuth_res_deg", lidar.azimuth_res_deg, 0.01, 10.0);
  Range("lidar.range_noise_m", lidar.range_noise_m, 0.0, 1.0);
  Range("lidar.max_range_m", lidar.max_range_m, 5.0, 300.0);
  Range("lidar.min_range_m", lidar.min_range_m, 0.0, lidar.max_range_m - 1.0);
  if (!lidar.t_b_l.allFinite() || lidar.t_b_l.norm() > 10.0) {
    throw ConfigError("lidar.t_b_l", "must be finite and within 10 m of the IMU");
  }
  for (int i = 0; i < 3; ++i) Range("lidar.rpy_b_l_deg", lidar.rpy_b_l_deg[i], -180.0, 180.0);

  Range("world.building_height_min_m", world.building_height_min_m, 2.0, 200.0);
  Range("world.building_height_max_m", world.building_height_max_m, world.building_height_min_m,
        200.0);
  Range("world.pole_spacing_m", world.pole_spacing_m, 5.0, 1000.0);
  Range("world.tree_prob", world.tree_prob, 0.0, 1.0);
  Range("world.parked_car_prob", world.parked_car_prob, 0.0, 1.0);

  Range("origin.lat_deg", origin.lat_deg, -85.0, 85.0);
  Range("origin.lon_deg", origin.lon_deg, -180.0, 180.0);
  Range("origin.alt_m", origin.alt_m, -1000.0, 10000.0);
}

SimConfig ParseSimConfig(const std::string& yaml_text) {
  const YAML::Node root = LoadOneYamlDocument(yaml_text);
  SimConfig c;
  MapReader r(root, "");
  r.Get("seed", &c.seed);
  r.Get("date", &c.date);
  r.Get("drive", &c.drive);
  {
    MapReader m = r.Child("city");
    m.Get("length_m", &c.city.length_m);
    m.Get("block_m", &c.city.block_m);
    m.Get("grid_blocks", &c.city.grid_blocks);
    m.Get("corner_radius_m", &c.city.corner_radius_m);
    m.Get("lane_offset_m", &c.city.lane_offset_m);
    m.Get("max_speed_mps", &c.city.max_speed_mps);
    m.Get("corner_lat_acc", &c.city.corner_lat_acc);
    m.Get("max_accel", &c.city.max_accel);
    m.Get("max_decel", &c.city.max_decel);
    m.Get("stationary_start_s", &c.city.stationary_start_s);
    m.Get("stationary_end_s", &c.city.stationary_end_s);
    m.Get("terrain_amplitude_m", &c.city.terrain_amplitude_m);
    m.Get("terrain_wavelength_m", &c.city.terrain_wavelength_m);
    m.Get("imu_height_m", &c.city.imu_height_m);
    m.Get("look_alike", &c.city.look_alike);
    m.Finish();
  }
  {
    MapReader m = r.Child("trajectory");
    m.Get("knot_s", &c.trajectory.knot_s);
    m.Get("smoothing", &c.trajectory.smoothing);
    m.Get("file", &c.trajectory.from_file.file);
    m.Get("format", &c.trajectory.from_file.format);
    m.Get("times", &c.trajectory.from_file.times);
    m.Get("calib", &c.trajectory.from_file.calib);
    m.Get("max_duration_s", &c.trajectory.from_file.max_duration_s);
    m.Finish();
  }
  {
    MapReader m = r.Child("imu");
    m.Get("rate_hz", &c.imu.rate_hz);
    m.Get("acc_white", &c.imu.noise.acc_white);
    m.Get("gyro_white", &c.imu.noise.gyro_white);
    m.Get("acc_bias_rw", &c.imu.noise.acc_bias_rw);
    m.Get("gyro_bias_rw", &c.imu.noise.gyro_bias_rw);
    m.Get("acc_bias_init", &c.imu.acc_bias_init);
    m.Get("gyro_bias_init", &c.imu.gyro_bias_init);
    m.Finish();
  }
  {
    MapReader m = r.Child("gnss");
    m.Get("rate_hz", &c.gnss.rate_hz);
    m.Get("sigma_h_m", &c.gnss.sigma_h_m);
    m.Get("sigma_v_m", &c.gnss.sigma_v_m);
    m.GetIntervals("outages", &c.gnss.outages);
    m.Get("outlier_prob", &c.gnss.outlier_prob);
    m.Get("outlier_m", &c.gnss.outlier_m);
    m.GetVec3("p_b_a", &c.gnss.p_b_a);
    m.Finish();
  }
  {
    MapReader m = r.Child("wheel");
    m.Get("sigma_mps", &c.wheel.sigma_mps);
    m.Get("scale_error", &c.wheel.scale_error);
    m.Finish();
  }
  {
    MapReader m = r.Child("lidar");
    m.Get("enabled", &c.lidar.enabled);
    m.Get("rate_hz", &c.lidar.rate_hz);
    m.Get("beams", &c.lidar.beams);
    m.Get("azimuth_res_deg", &c.lidar.azimuth_res_deg);
    m.Get("range_noise_m", &c.lidar.range_noise_m);
    m.Get("min_range_m", &c.lidar.min_range_m);
    m.Get("max_range_m", &c.lidar.max_range_m);
    m.GetVec3("t_b_l", &c.lidar.t_b_l);
    m.GetVec3("rpy_b_l_deg", &c.lidar.rpy_b_l_deg);
    m.Finish();
  }
  {
    MapReader m = r.Child("world");
    m.Get("building_height_min_m", &c.world.building_height_min_m);
    m.Get("building_height_max_m", &c.world.building_height_max_m);
    m.Get("pole_spacing_m", &c.world.pole_spacing_m);
    m.Get("tree_prob", &c.world.tree_prob);
    m.Get("parked_car_prob", &c.world.parked_car_prob);
    m.Finish();
  }
  {
    MapReader m = r.Child("origin");
    m.Get("lat_deg", &c.origin.lat_deg);
    m.Get("lon_deg", &c.origin.lon_deg);
    m.Get("alt_m", &c.origin.alt_m);
    m.Finish();
  }
  r.Finish();
  c.Validate();
  return c;
}

SimConfig LoadSimConfig(const std::string& path) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) {
    throw InputError(path, 0,
                     std::filesystem::is_directory(path, ec)
                         ? "is a folder, not a simulator configuration"
                         : "cannot open the simulator configuration (no such file)");
  }
  std::ifstream in(path);
  if (!in) throw InputError(path, 0, "cannot open the simulator configuration");
  std::stringstream ss;
  ss << in.rdbuf();
  return ParseSimConfig(ss.str());
}

std::string SimConfigToYaml(const SimConfig& c) {
  std::ostringstream o;
  o << std::setprecision(17);
  const auto vec = [](const Eigen::Vector3d& v) {
    std::ostringstream s;
    s << std::setprecision(17) << "[" << v.x() << ", " << v.y() << ", " << v.z() << "]";
    return s.str();
  };
  const auto b = [](bool v) { return v ? "true" : "false"; };
  o << "# fusemap sim: every parameter of this drive (units in sim/README.md)\n";
  o << "seed: " << c.seed << "\n";
  o << "date: \"" << c.date << "\"\n";
  o << "drive: " << c.drive << "\n";
  o << "city:\n"
    << "  length_m: " << c.city.length_m << "\n"
    << "  block_m: " << c.city.block_m << "\n"
    << "  grid_blocks: " << c.city.grid_blocks << "\n"
    << "  corner_radius_m: " << c.city.corner_radius_m << "\n"
    << "  lane_offset_m: " << c.city.lane_offset_m << "\n"
    << "  max_speed_mps: " << c.city.max_speed_mps << "\n"
    << "  corner_lat_acc: " << c.city.corner_lat_acc << "\n"
    << "  max_accel: " << c.city.max_accel << "\n"
    << "  max_decel: " << c.city.max_decel << "\n"
    << "  stationary_start_s: " << c.city.stationary_start_s << "\n"
    << "  stationary_end_s: " << c.city.stationary_end_s << "\n"
    << "  terrain_amplitude_m: " << c.city.terrain_amplitude_m << "\n"
    << "  terrain_wavelength_m: " << c.city.terrain_wavelength_m << "\n"
    << "  imu_height_m: " << c.city.imu_height_m << "\n"
    << "  look_alike: " << b(c.city.look_alike) << "\n";
  o << "trajectory:\n"
    << "  knot_s: " << c.trajectory.knot_s << "\n"
    << "  smoothing: " << c.trajectory.smoothing << "\n"
    << "  file: \"" << c.trajectory.from_file.file << "\"\n"
    << "  format: \"" << c.trajectory.from_file.format << "\"\n"
    << "  times: \"" << c.trajectory.from_file.times << "\"\n"
    << "  calib: \"" << c.trajectory.from_file.calib << "\"\n"
    << "  max_duration_s: " << c.trajectory.from_file.max_duration_s << "\n";
  o << "imu:\n"
    << "  rate_hz: " << c.imu.rate_hz << "\n"
    << "  acc_white: " << c.imu.noise.acc_white << "      # m/s^2/sqrt(Hz)\n"
    << "  gyro_white: " << c.imu.noise.gyro_white << "    # rad/s/sqrt(Hz)\n"
    << "  acc_bias_rw: " << c.imu.noise.acc_bias_rw << "   # m/s^3/sqrt(Hz)\n"
    << "  gyro_bias_rw: " << c.imu.noise.gyro_bias_rw << "  # rad/s^2/sqrt(Hz)\n"
    << "  acc_bias_init: " << c.imu.acc_bias_init << "\n"
    << "  gyro_bias_init: " << c.imu.gyro_bias_init << "\n";
  o << "gnss:\n"
    << "  rate_hz: " << c.gnss.rate_hz << "\n"
    << "  sigma_h_m: " << c.gnss.sigma_h_m << "\n"
    << "  sigma_v_m: " << c.gnss.sigma_v_m << "\n"
    << "  outages: [";
  for (size_t i = 0; i < c.gnss.outages.size(); ++i) {
    o << (i ? ", " : "") << "[" << c.gnss.outages[i][0] << ", " << c.gnss.outages[i][1] << "]";
  }
  o << "]\n"
    << "  outlier_prob: " << c.gnss.outlier_prob << "\n"
    << "  outlier_m: " << c.gnss.outlier_m << "\n"
    << "  p_b_a: " << vec(c.gnss.p_b_a) << "\n";
  o << "wheel:\n"
    << "  sigma_mps: " << c.wheel.sigma_mps << "\n"
    << "  scale_error: " << c.wheel.scale_error << "\n";
  o << "lidar:\n"
    << "  enabled: " << b(c.lidar.enabled) << "\n"
    << "  rate_hz: " << c.lidar.rate_hz << "\n"
    << "  beams: " << c.lidar.beams << "\n"
    << "  azimuth_res_deg: " << c.lidar.azimuth_res_deg << "\n"
    << "  range_noise_m: " << c.lidar.range_noise_m << "\n"
    << "  min_range_m: " << c.lidar.min_range_m << "\n"
    << "  max_range_m: " << c.lidar.max_range_m << "\n"
    << "  t_b_l: " << vec(c.lidar.t_b_l) << "\n"
    << "  rpy_b_l_deg: " << vec(c.lidar.rpy_b_l_deg) << "\n";
  o << "world:\n"
    << "  building_height_min_m: " << c.world.building_height_min_m << "\n"
    << "  building_height_max_m: " << c.world.building_height_max_m << "\n"
    << "  pole_spacing_m: " << c.world.pole_spacing_m << "\n"
    << "  tree_prob: " << c.world.tree_prob << "\n"
    << "  parked_car_prob: " << c.world.parked_car_prob << "\n";
  o << "origin:\n"
    << "  lat_deg: " << c.origin.lat_deg << "\n"
    << "  lon_deg: " << c.origin.lon_deg << "\n"
    << "  alt_m: " << c.origin.alt_m << "\n";
  return o.str();
}

}  // namespace fusemap::sim
