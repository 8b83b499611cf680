// Procedural drives and the worlds around them.
//
// The city: a square grid of streets (block_m apart), the route a seeded random walk over the
// grid's nodes (no U-turns) that must drive at least one street twice (loops), rounded corners,
// right-hand lane, Gaussian-smoothed so the curvature is continuous, a speed profile limited by
// max speed, lateral and longitudinal acceleration, and hills from the Terrain. Blocks are lined
// with buildings, the streets with parked cars, poles and trees, none on the roadway.
//
// Around a given trajectory: the same street furniture and facades placed along the route,
// every object kept clear of every part of the route.
#pragma once

#include <Eigen/Core>
#include <vector>

#include "fusemap/sim/sim_config.h"
#include "fusemap/sim/trajectory.h"
#include "fusemap/sim/world.h"

namespace fusemap::sim {

struct CityDrive {
  std::vector<MotionSample> samples;   ///< dense motion (20 Hz) to fit the trajectory to
  std::vector<Eigen::Vector2i> route;  ///< grid nodes driven through
  double route_length_m = 0.0;         ///< driven length of the lane path
  int repeated_streets = 0;            ///< streets driven more than once
  World world;
};

/// The default procedural city drive of `config.city`, deterministic from `config.seed`.
CityDrive BuildCityDrive(const SimConfig& config);

}  // namespace fusemap::sim
