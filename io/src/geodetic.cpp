#include "fusemap/io/geodetic.h"

#include <GeographicLib/LocalCartesian.hpp>

namespace fusemap {

Eigen::Vector3d GeodeticToEnu(const Geodetic& origin, const Geodetic& p) {
  const GeographicLib::LocalCartesian enu(origin.lat_deg, origin.lon_deg, origin.alt_m);
  Eigen::Vector3d out;
  enu.Forward(p.lat_deg, p.lon_deg, p.alt_m, out.x(), out.y(), out.z());
  return out;
}

}  // namespace fusemap
