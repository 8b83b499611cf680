// Short, fast simulator configurations shared by the simulator and pipeline tests.
#pragma once

#include "fusemap/sim/sim_config.h"
#include "fusemap/sim/simulate.h"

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

// T_w_b at t_ns from the IMU-rate ground truth (linear position, slerp rotation).
inline SE3 TruthAt(const SimResult& r, int64_t t_ns) {
  const int64_t dt = r.truth[1].t_ns - r.truth[0].t_ns;
  const size_t i = static_cast<size_t>((t_ns - r.truth[0].t_ns) / dt);
  const NavState& a = r.truth[i];
  const NavState& b = r.truth[i + 1];
  const double f = static_cast<double>(t_ns - a.t_ns) / static_cast<double>(b.t_ns - a.t_ns);
  return SE3(a.q.slerp(f, b.q), a.p + f * (b.p - a.p));
}

}  // namespace fusemap::sim::test
