// The static world the lidar sees: the terrain plus simple primitives (yaw-oriented boxes for
// buildings and parked cars, vertical cylinders for poles and trunks, spheres for tree crowns),
// indexed by a uniform 2-D grid for ray casting.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <vector>

#include "fusemap/sim/terrain.h"

namespace fusemap::sim {

enum class Material : uint8_t { kGround, kBuilding, kPole, kTrunk, kCrown, kCar };

struct Primitive {
  enum class Kind : uint8_t { kBox, kCylinder, kSphere };
  Kind kind = Kind::kBox;
  Material material = Material::kBuilding;
  float reflectivity = 0.3f;
  Eigen::Vector3d center = Eigen::Vector3d::Zero();  ///< box: centre; cylinder: (x, y, z_bottom)
  Eigen::Vector3d half = Eigen::Vector3d::Zero();    ///< box: half sizes in its own frame
  double yaw = 0.0;                                  ///< box heading about z
  double cos_yaw = 1.0, sin_yaw = 0.0;               ///< set by World from yaw
  double radius = 0.0;                               ///< cylinder, sphere
  double height = 0.0;                               ///< cylinder
};

/// What a ray hit: distance, surface normal (unit, facing the ray), reflectivity, and the id
/// (kGroundId for the terrain, else the index into World::primitives()).
struct RayHit {
  double t = 0.0;
  Eigen::Vector3d normal = Eigen::Vector3d::UnitZ();
  float reflectivity = 0.0f;
  uint32_t id = 0;
};

class World {
 public:
  static constexpr uint32_t kGroundId = 0xffffffffu;

  World() = default;
  World(Terrain terrain, std::vector<Primitive> primitives, double cell_m = 4.0);

  /// The closest hit of o + t d (|d| = 1) with t in (0, t_max]; false when none.
  bool Raycast(const Eigen::Vector3d& o, const Eigen::Vector3d& d, double t_max, RayHit* hit) const;
  /// Same, with the ground height and gradient under o known (one lidar column shares them).
  bool Raycast(const Eigen::Vector3d& o, const Eigen::Vector3d& d, double t_max, double h0,
               const Eigen::Vector2d& g0, RayHit* hit) const;

  /// Distance of p from the surface of the terrain (vertical) or of primitive `id`, for tests.
  double SurfaceDistance(uint32_t id, const Eigen::Vector3d& p) const;

  const Terrain& terrain() const { return terrain_; }
  const std::vector<Primitive>& primitives() const { return prims_; }

 private:
  bool HitPrimitive(const Primitive& p, const Eigen::Vector3d& o, const Eigen::Vector3d& d,
                    double t_max, double* t, Eigen::Vector3d* n) const;

  Terrain terrain_;
  std::vector<Primitive> prims_;
  double cell_ = 4.0;
  double x0_ = 0.0, y0_ = 0.0;
  int nx_ = 0, ny_ = 0;
  double z_top_ = 0.0;                ///< highest point of any primitive
  std::vector<uint32_t> cell_start_;  ///< CSR: primitives of cell c at [start[c], start[c+1])
  std::vector<uint32_t> cell_items_;
};

}  // namespace fusemap::sim
