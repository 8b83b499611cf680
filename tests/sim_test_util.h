// Short, fast simulator configurations shared by the simulator and pipeline tests.
#pragma once

#include "fusemap/sim/sim_config.h"

namespace fusemap::sim::test {

/// A city drive round two 60 m blocks with a coarse lidar (fast enough for unit tests).
inline SimConfig ShortDrive(uint64_t seed = 7, double length_m = 400.0) {
  SimConfig c;
  c.seed = seed;
  c.city.length_m = length_m;
  c.city.block_m = 60.0;
  c.city.grid_blocks = 2;
  c.city.stationary_start_s = 2.0;
  c.city.stationary_end_s = 0.5;
  c.lidar.beams = 32;
  c.lidar.azimuth_res_deg = 1.0;
  return c;
}

}  // namespace fusemap::sim::test
