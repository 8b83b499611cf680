// Geodetic positions in a local East-North-Up frame (WGS84, GeographicLib LocalCartesian): the
// frame fusemap's world w is when a log's ground truth is anchored at a geodetic origin.
#pragma once
#include <Eigen/Core>

namespace fusemap {

struct Geodetic {
  double lat_deg = 0.0;
  double lon_deg = 0.0;
  double alt_m = 0.0;
};

/// Local ENU coordinates [m] of `p` in the frame anchored at `origin`.
Eigen::Vector3d GeodeticToEnu(const Geodetic& origin, const Geodetic& p);

}  // namespace fusemap
