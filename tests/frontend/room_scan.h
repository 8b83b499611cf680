// A box-shaped room seen from inside, for front-end tests that need a scan which registers.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <random>

#include "fusemap/core/types.h"

namespace fusemap::frontend {

/// The room, 20 x 16 x 6 m with a pillar (enough planes to register), seen from `offset`:
/// 42,000 points from the seeded generator, stamped t_ns.
inline LidarScan RoomScan(int64_t t_ns, const Eigen::Vector3d& offset, uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  LidarScan s;
  s.t_ns = s.t_start_ns = s.t_end_ns = t_ns;
  auto add = [&](const Eigen::Vector3d& p_w) {
    const Eigen::Vector3d p = p_w - offset;
    LidarPoint lp;
    lp.x = static_cast<float>(p.x());
    lp.y = static_cast<float>(p.y());
    lp.z = static_cast<float>(p.z());
    s.points.push_back(lp);
  };
  for (int i = 0; i < 6000; ++i) {
    add({10.0 * u(rng), 8.0 * u(rng), -2.0});       // floor
    add({10.0, 8.0 * u(rng), 1.0 + 3.0 * u(rng)});  // walls
    add({-10.0, 8.0 * u(rng), 1.0 + 3.0 * u(rng)});
    add({10.0 * u(rng), 8.0, 1.0 + 3.0 * u(rng)});
    add({10.0 * u(rng), -8.0, 1.0 + 3.0 * u(rng)});
    add({4.0 + 0.5 * u(rng), 3.0, 1.0 + 3.0 * u(rng)});  // pillar faces
    add({4.0, 3.0 + 0.5 * u(rng), 1.0 + 3.0 * u(rng)});
  }
  return s;
}

}  // namespace fusemap::frontend
