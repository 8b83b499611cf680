// Scan Context (Kim & Kim, IROS 2018): a polar grid of the highest point per (ring, sector), a
// rotation-invariant ring key for candidate search, and a column-shift distance that also gives
// the yaw between two places.
#pragma once

#include <Eigen/Core>
#include <vector>

#include "fusemap/frontend/cloud_points.h"

namespace fusemap::frontend {

struct ScanContextOptions {
  int rings = 20;
  int sectors = 60;
  double max_radius = 80.0;    ///< [m]
  double height_offset = 2.0;  ///< added to z so the ground is positive [m] (lidar height)
};

struct ScanContext {
  Eigen::MatrixXf grid;      ///< rings x sectors, max (z + offset), 0 where empty
  Eigen::VectorXf ring_key;  ///< per ring: fraction of occupied sectors
};

/// Descriptor of points in the lidar frame (z up). Sector s covers azimuth
/// [s, s + 1) * 2 pi / sectors measured from +x counter-clockwise.
ScanContext MakeScanContext(const std::vector<Eigen::Vector3d>& points_l,
                            const ScanContextOptions& options = {});
/// The same over a stored cloud's records, read in place.
ScanContext MakeScanContext(const CloudPoints& points_l, const ScanContextOptions& options = {});

struct ScanContextMatch {
  double distance = 1.0;  ///< mean column cosine distance in [0, 1] (0 = identical)
  int shift = 0;          ///< sectors: column s of `query` matches column s + shift of `candidate`
  double yaw = 0.0;       ///< yaw of the query in the candidate's frame [rad]
};

/// Best column shift between two descriptors of the same options.
ScanContextMatch CompareScanContexts(const ScanContext& query, const ScanContext& candidate);

}  // namespace fusemap::frontend
