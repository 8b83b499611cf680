// The one layout of a key frame's downsampled cloud from the odometry to the outputs: float x, y,
// z, intensity per point (16 bytes, the cloud store's record and scratch-file layout). The
// odometry makes it, the cloud store keeps it (moved, not converted) and hands it out shared, so
// that loop closure, the map sharpness and the map writers read it in place.
#pragma once

#include <Eigen/Core>
#include <memory>
#include <vector>

namespace fusemap {

struct CloudPoint {
  float x = 0.f, y = 0.f, z = 0.f;
  float intensity = 0.f;
  Eigen::Vector3d xyz() const { return {x, y, z}; }
};
static_assert(sizeof(CloudPoint) == 4 * sizeof(float), "CloudPoint is the store's 16-byte record");

using CloudPoints = std::vector<CloudPoint>;
/// A stored cloud, read-only: whoever holds it keeps it alive, also after the store let it go.
using SharedCloud = std::shared_ptr<const CloudPoints>;

}  // namespace fusemap
