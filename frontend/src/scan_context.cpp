#include "fusemap/frontend/scan_context.h"

#include <cmath>

namespace fusemap::frontend {

namespace {

template <class Point>
ScanContext Describe(const std::vector<Point>& points_l, const ScanContextOptions& o) {
  ScanContext sc;
  sc.grid = Eigen::MatrixXf::Zero(o.rings, o.sectors);
  for (const Point& point : points_l) {
    const Eigen::Vector3d& p = PositionOf(point);  // a temporary for a record, kept alive
    const double r = std::hypot(p.x(), p.y());
    if (!(r < o.max_radius)) continue;
    double az = std::atan2(p.y(), p.x());
    if (az < 0) az += 2.0 * M_PI;
    const int ring = std::min(o.rings - 1, static_cast<int>(r / o.max_radius * o.rings));
    const int sector = std::min(o.sectors - 1, static_cast<int>(az / (2.0 * M_PI) * o.sectors));
    const float h = static_cast<float>(std::max(0.0, p.z() + o.height_offset));
    float& cell = sc.grid(ring, sector);
    cell = std::max(cell, h);
  }
  sc.ring_key.resize(o.rings);
  for (int r = 0; r < o.rings; ++r) {
    sc.ring_key[r] =
        static_cast<float>((sc.grid.row(r).array() > 0.f).count()) / static_cast<float>(o.sectors);
  }
  return sc;
}

}  // namespace

ScanContext MakeScanContext(const std::vector<Eigen::Vector3d>& points_l,
                            const ScanContextOptions& o) {
  return Describe(points_l, o);
}

ScanContext MakeScanContext(const CloudPoints& points_l, const ScanContextOptions& o) {
  return Describe(points_l, o);
}

ScanContextMatch CompareScanContexts(const ScanContext& q, const ScanContext& c) {
  ScanContextMatch best;
  const int sectors = static_cast<int>(q.grid.cols());
  if (c.grid.cols() != sectors || c.grid.rows() != q.grid.rows()) return best;
  Eigen::VectorXf qn(sectors), cn(sectors);
  for (int s = 0; s < sectors; ++s) {
    qn[s] = q.grid.col(s).norm();
    cn[s] = c.grid.col(s).norm();
  }
  for (int shift = 0; shift < sectors; ++shift) {
    double sum = 0.0;
    int used = 0;
    for (int s = 0; s < sectors; ++s) {
      const int cs = (s + shift) % sectors;
      if (qn[s] == 0.f || cn[cs] == 0.f) continue;
      sum += q.grid.col(s).dot(c.grid.col(cs)) / (qn[s] * cn[cs]);
      ++used;
    }
    if (used == 0) continue;
    const double d = 1.0 - sum / used;
    if (d < best.distance) {
      best.distance = d;
      best.shift = shift;
    }
  }
  // Query sector s (azimuth a in the query frame) sees what the candidate sees at sector
  // s + shift (azimuth a + shift * width): the query is rotated by +shift * width.
  double yaw = best.shift * 2.0 * M_PI / sectors;
  if (yaw > M_PI) yaw -= 2.0 * M_PI;
  best.yaw = yaw;
  return best;
}

}  // namespace fusemap::frontend
