#include "fusemap/pipeline/scan_check.h"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>

namespace fusemap::pipeline {

const char* ScanFaultName(ScanFault fault) {
  switch (fault) {
    case ScanFault::kNone:
      return "";
    case ScanFault::kBeyondRange:
      return "beyond_sensor_range";
    case ScanFault::kSinglePoint:
      return "all_at_one_point";
    case ScanFault::kNoSpread:
      return "non_physical_spread";
  }
  return "";
}

ScanFault CheckScan(const LidarScan& scan, const ScanCheckOptions& options) {
  const double far2 = options.max_range_m * options.max_range_m;
  size_t finite = 0, far = 0;
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(INFINITY);
  Eigen::Vector3d hi = Eigen::Vector3d::Constant(-INFINITY);
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  Eigen::Matrix3d sum_sq = Eigen::Matrix3d::Zero();
  for (const LidarPoint& p : scan.points) {
    const Eigen::Vector3d x(p.x, p.y, p.z);
    if (!x.allFinite()) continue;
    ++finite;
    if (x.squaredNorm() > far2) {
      ++far;
      continue;
    }
    lo = lo.cwiseMin(x);
    hi = hi.cwiseMax(x);
    sum += x;
    sum_sq += x * x.transpose();
  }
  if (finite < 3) return ScanFault::kNone;
  if (static_cast<double>(far) > options.max_far_fraction * static_cast<double>(finite)) {
    return ScanFault::kBeyondRange;
  }
  const size_t near = finite - far;
  if (near < 3) return ScanFault::kNone;
  if ((hi - lo).maxCoeff() < options.min_extent_m) return ScanFault::kSinglePoint;
  const double n = static_cast<double>(near);
  const Eigen::Vector3d mean = sum / n;
  const Eigen::Matrix3d cov = sum_sq / n - mean * mean.transpose();
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(cov, Eigen::EigenvaluesOnly);
  const double second = std::max(0.0, eig.eigenvalues()[1]);  // ascending order
  if (std::sqrt(second) < options.min_spread_m) return ScanFault::kNoSpread;
  return ScanFault::kNone;
}

}  // namespace fusemap::pipeline
