#include "traffic.h"

#include <cmath>
#include <random>

#include "placement.h"

namespace fusemap::sim::detail {
namespace {

// Whether the car ever overlaps the ego vehicle (with a margin) along the ego motion.
bool Conflicts(const MovingCar& car, const std::vector<MotionSample>& ego) {
  const Vector2d left(-car.u.y(), car.u.x());
  for (const MotionSample& m : ego) {
    const Vector2d rel = m.p.head<2>() - car.Position(m.t);
    if (std::abs(rel.dot(car.u)) < 7.0 && std::abs(rel.dot(left)) < 2.5) return true;
  }
  return false;
}

}  // namespace

std::vector<MovingCar> PlaceTraffic(const SimConfig& config, const Eigen::Vector2d& origin,
                                    const std::vector<MotionSample>& ego) {
  const CityConfig& c = config.city;
  const double B = c.block_m;
  const double lo = -1.0 * B, hi = (c.grid_blocks + 1) * B;
  std::vector<MovingCar> cars;
  for (int i = 0; i < config.world.moving_cars; ++i) {
    std::mt19937_64 rng = Stream(config.seed, 400000 + static_cast<uint64_t>(i));
    for (int attempt = 0; attempt < 100; ++attempt) {
      const bool along_x = Uniform(rng, 0.0, 1.0) < 0.5;
      const int line = std::uniform_int_distribution<int>(0, c.grid_blocks)(rng);
      const bool forward = Uniform(rng, 0.0, 1.0) < 0.5;
      MovingCar car;
      const double a = line * B, from = forward ? lo : hi;
      car.start = (along_x ? Vector2d(from, a) : Vector2d(a, from)) - origin;
      car.u = (along_x ? Vector2d(1, 0) : Vector2d(0, 1)) * (forward ? 1.0 : -1.0);
      car.start += c.lane_offset_m * Vector2d(car.u.y(), -car.u.x());  // right-hand lane
      car.span = hi - lo;
      car.speed = Uniform(rng, 5.0, 11.0);
      car.s0 = Uniform(rng, 0.0, car.span);
      car.reflectivity = static_cast<float>(Uniform(rng, 0.3, 0.9));
      if (!Conflicts(car, ego)) {
        cars.push_back(car);
        break;
      }
    }
  }
  return cars;
}

}  // namespace fusemap::sim::detail
