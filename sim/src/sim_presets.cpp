// The named starting points of a simulator configuration (`preset:` in the YAML).
#include "fusemap/core/error.h"
#include "fusemap/sim/sim_config.h"

namespace fusemap::sim {

SimConfig RealisticSimConfig() {
  SimConfig c;
  c.preset = "realistic";
  // Lidar: Velodyne HDL-64E S2 (KITTI): < 2 cm (1 sigma) range accuracy, 50 m range on
  // pavement (reflectivity ~0.1) and 120 m on cars and foliage (~0.8), a beam footprint of about
  // 2 mrad; a few per cent of returns missing; stamps a few ms off the IMU clock.
  c.lidar.range_noise_m = 0.015;
  c.lidar.range_noise_per_m = 0.0002;
  c.lidar.dropout_prob = 0.02;
  c.lidar.detection_range_m = 120.0;
  c.lidar.beam_divergence_deg = 0.115;
  c.lidar.mixed_pixel_gap_m = 0.5;
  c.lidar.time_offset_s = 0.004;
  // Intrinsic calibration: KITTI's scans fire about 0.22 deg above the nominal elevations
  // (Deschaud, IMLS-SLAM, 2018); per-beam residuals of the factory calibration.
  c.lidar.elevation_bias_deg = 0.22;
  c.lidar.beam_elevation_sigma_deg = 0.02;
  c.lidar.beam_range_sigma_m = 0.01;
  // World: porous tree crowns and bushes, a road surface rough at the centimetre level, traffic.
  c.world.foliage_depth_m = 0.3;
  c.world.bush_prob = 0.5;
  c.world.ground_roughness_m = 0.01;
  c.world.moving_cars = 8;
  // IMU: a MEMS unit of the Xsens MTi-1 class (bias instability 0.03 mg and 10 deg/h), 0.1 %
  // scale-factor errors after calibration.
  c.imu.acc_bias_instability = 3.0e-4;
  c.imu.gyro_bias_instability = 4.8e-5;
  c.imu.bias_corr_time_s = 100.0;
  c.imu.acc_scale_sigma = 1.0e-3;
  c.imu.gyro_scale_sigma = 1.0e-3;
  // GNSS: code solution in a street canyon, metre-level multipath correlated over tens of
  // seconds, two outages.
  c.gnss.multipath_sigma_m = 1.5;
  c.gnss.multipath_tau_s = 20.0;
  c.gnss.multipath_range_m = 25.0;
  c.gnss.outages = {{60.0, 80.0}, {140.0, 150.0}};
  return c;
}

SimConfig PresetSimConfig(const std::string& name) {
  if (name == "plain") return SimConfig{};
  if (name == "realistic") return RealisticSimConfig();
  throw ConfigError("preset", "must be plain or realistic, got '" + name + "'");
}

}  // namespace fusemap::sim
