// `fusemap imu-check`: reads EuRoC-form IMU and ground truth, runs the IMU check, prints it.
#include <fmt/format.h>
#include <yaml-cpp/yaml.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "commands.h"
#include "fusemap/core/error.h"
#include "fusemap/io/euroc_csv.h"
#include "imu_check_report.h"

namespace fusemap::app {
namespace {

constexpr double kMaxDensity = 100.0;

// Reads the four densities from a YAML file: EuRoC's sensor.yaml keys, or fusemap's
// `imu: noise: {acc_white, gyro_white, acc_bias_rw, gyro_bias_rw}` (also accepted at top level).
ImuNoise ReadNoiseYaml(const std::string& path) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) throw InputError(path, 0, "not a readable file");
  std::ifstream in(path);
  if (!in) throw InputError(path, 0, "cannot open file");
  std::stringstream text;
  std::string line;
  int n = 0;
  while (std::getline(in, line)) {
    // OpenCV-style files (EuRoC) start with a "%YAML:1.0" directive yaml-cpp does not accept.
    if (n++ == 0 && line.rfind("%YAML", 0) == 0) continue;
    text << line << "\n";
  }
  YAML::Node root;
  try {
    root = YAML::Load(text.str());
  } catch (const YAML::Exception& e) {
    throw InputError(path, e.mark.line + 1, "YAML: " + e.msg);
  }
  if (!root.IsMap()) {
    throw InputError(path, 0,
                     "the top level must be a map of noise densities, not a " +
                         std::string(root.IsSequence() ? "list" : "scalar or nothing"));
  }
  YAML::Node node = root;
  if (root["imu"] && root["imu"].IsMap() && root["imu"]["noise"])
    node = root["imu"]["noise"];
  else if (root["noise"])
    node = root["noise"];
  if (!node.IsMap()) throw InputError(path, node.Mark().line + 1, "the noise section is not a map");
  const std::pair<const char*, const char*> keys[] = {{"acc_white", "accelerometer_noise_density"},
                                                      {"gyro_white", "gyroscope_noise_density"},
                                                      {"acc_bias_rw", "accelerometer_random_walk"},
                                                      {"gyro_bias_rw", "gyroscope_random_walk"}};
  double values[4];
  for (int k = 0; k < 4; ++k) {
    const YAML::Node v = node[keys[k].first] ? node[keys[k].first] : node[keys[k].second];
    if (!v) {
      throw InputError(path, 0,
                       std::string("missing noise density '") + keys[k].first + "' (or '" +
                           keys[k].second + "')");
    }
    try {
      values[k] = v.as<double>();
    } catch (const YAML::Exception&) {
      throw InputError(path, v.Mark().line + 1,
                       std::string("noise density '") + keys[k].first + "' is not a number");
    }
  }
  for (int k = 0; k < 4; ++k) {
    if (!(values[k] > 0.0 && values[k] <= kMaxDensity)) {
      const YAML::Node v = node[keys[k].first] ? node[keys[k].first] : node[keys[k].second];
      throw InputError(path, v.Mark().line + 1,
                       fmt::format("noise density '{}' must be in (0, {}], got {}", keys[k].first,
                                   kMaxDensity, values[k]));
    }
  }
  return {values[0], values[1], values[2], values[3]};
}

// Densities as the pipeline configuration bounds them (noise.*): finite, in (0, 100].
void CheckDensity(const std::string& field, double value) {
  if (!(value > 0.0 && value <= kMaxDensity)) {
    throw ConfigError(
        field, fmt::format("must be a noise density in (0, {}], got {}", kMaxDensity, value));
  }
}

}  // namespace

void PrintImuCheck(std::ostream& os, const ImuCheckResult& r, const ImuCheckOptions& options,
                   const std::string& title, bool json) {
  if (json) {
    auto stats = [](const Percentiles& p) {
      return nlohmann::json{{"median", p.median}, {"p95", p.p95}, {"max", p.max}};
    };
    nlohmann::json j;
    j["windows"] = r.windows.size();
    j["window_s"] = options.window_s;
    j["r_p_m"] = stats(r.p);
    j["r_theta_deg"] = stats(r.theta_deg);
    j["r_v_mps"] = stats(r.v);
    j["mean_nees"] = r.mean_nees;
    j["nees_dof"] = 9;
    j["suggested_noise_scale"] = r.suggested_noise_scale;
    j["noise"] = {{"acc_white", options.noise.acc_white},
                  {"gyro_white", options.noise.gyro_white},
                  {"acc_bias_rw", options.noise.acc_bias_rw},
                  {"gyro_bias_rw", options.noise.gyro_bias_rw}};
    os << j.dump(2) << "\n";
    return;
  }
  os << fmt::format("{}: {} windows of {:.2f} s\n", title, r.windows.size(), options.window_s);
  os << fmt::format("  {:<18}{:>11}{:>11}{:>11}\n", "", "median", "95th", "max");
  auto row = [&](const char* name, const Percentiles& p, const char* f) {
    os << fmt::format("  {:<18}", name) << fmt::format(fmt::runtime(f), p.median, p.p95, p.max)
       << "\n";
  };
  row("|r_p|     [m]", r.p, "{:>11.4f}{:>11.4f}{:>11.4f}");
  row("|r_theta| [deg]", r.theta_deg, "{:>11.4f}{:>11.4f}{:>11.4f}");
  row("|r_v|     [m/s]", r.v, "{:>11.4f}{:>11.4f}{:>11.4f}");
  os << fmt::format("  mean NEES of (p, theta, v): {:.2f} (consistent: 9)\n", r.mean_nees);
  os << fmt::format(
      "  densities: acc {:.3g} m/s^2/sqrt(Hz), gyro {:.3g} rad/s/sqrt(Hz), acc rw {:.3g} "
      "m/s^3/sqrt(Hz), "
      "gyro rw {:.3g} rad/s^2/sqrt(Hz)\n",
      options.noise.acc_white, options.noise.gyro_white, options.noise.acc_bias_rw,
      options.noise.gyro_bias_rw);
  os << fmt::format(
      "  noise scale for a consistent NEES: {:.3f} (multiply all four densities; assumes the "
      "residuals are IMU noise, not ground-truth error)\n",
      r.suggested_noise_scale);
}

int RunImuCheckCommand(const ImuCheckCommandOptions& o) {
  ImuCheckOptions options;
  options.window_s = o.window_s;
  if (!o.noise_yaml.empty()) options.noise = ReadNoiseYaml(o.noise_yaml);
  const std::pair<const char*, const std::optional<double>*> given[] = {
      {"--acc-noise", &o.acc_white},
      {"--gyro-noise", &o.gyro_white},
      {"--acc-random-walk", &o.acc_bias_rw},
      {"--gyro-random-walk", &o.gyro_bias_rw}};
  double* const target[] = {&options.noise.acc_white, &options.noise.gyro_white,
                            &options.noise.acc_bias_rw, &options.noise.gyro_bias_rw};
  for (int k = 0; k < 4; ++k) {
    if (!given[k].second->has_value()) continue;
    CheckDensity(given[k].first, given[k].second->value());
    *target[k] = given[k].second->value();
  }
  if (!(o.max_gap_s > 0.0) || !std::isfinite(o.max_gap_s)) {
    throw ConfigError("--max-gap", "must be a finite number of seconds > 0, got " +
                                       fmt::format("{}", o.max_gap_s));
  }
  EurocReadOptions read;
  read.max_imu_gap_s = o.max_gap_s;
  const auto imu = ReadEurocImu(o.imu, read);
  const auto gt = ReadEurocGroundTruth(o.gt);
  const ImuCheckResult r = RunImuCheck(imu, gt, options);
  PrintImuCheck(std::cout, r, options, "fusemap imu-check", o.json);
  return 0;
}

}  // namespace fusemap::app
