// Moving cars for the city drive (internal): each drives one straight street of the grid in its
// right-hand lane at a constant speed, wrapping at the streets' far ends beyond the route, and
// is placed so that it never comes near the ego vehicle.
#pragma once

#include <Eigen/Core>
#include <vector>

#include "fusemap/sim/sim_config.h"
#include "fusemap/sim/trajectory.h"
#include "fusemap/sim/world.h"

namespace fusemap::sim::detail {

/// `config.world.moving_cars` cars on the streets of the grid (city coordinates shifted by
/// -origin), clear of the ego motion `ego`; deterministic from the seed. A car that finds no
/// clear placement in many tries is left out.
std::vector<MovingCar> PlaceTraffic(const SimConfig& config, const Eigen::Vector2d& origin,
                                    const std::vector<MotionSample>& ego);

}  // namespace fusemap::sim::detail
