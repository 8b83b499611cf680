#include "fusemap/eval/map_sharpness.h"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <string>
#include <unordered_map>

#include "fusemap/core/error.h"

namespace fusemap::eval {
namespace {

struct Moments {
  int n = 0;
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  Eigen::Matrix3d sum_sq = Eigen::Matrix3d::Zero();
};

uint64_t Key(const Eigen::Vector3d& p, double inv) {
  constexpr uint64_t kMask = (uint64_t{1} << 21) - 1;
  const auto c = [&](double v) {
    return static_cast<uint64_t>(static_cast<int64_t>(std::floor(v * inv))) & kMask;
  };
  return (c(p.x()) << 42) | (c(p.y()) << 21) | c(p.z());
}

}  // namespace

struct MapSharpnessAccumulator::Voxels {
  // Moments about each voxel's first point keep the sums well conditioned far from the origin.
  std::unordered_map<uint64_t, std::pair<Eigen::Vector3d, Moments>> map;
};

MapSharpnessAccumulator::MapSharpnessAccumulator(const MapSharpnessOptions& options)
    : options_(options), voxels_(std::make_unique<Voxels>()) {
  if (!(options.voxel_size > 0.0)) {
    throw ConfigError("voxel_size", "must be > 0, got " + std::to_string(options.voxel_size));
  }
  if (options.min_points < 4) {
    throw ConfigError("min_points", "must be >= 4, got " + std::to_string(options.min_points));
  }
  inv_ = 1.0 / options.voxel_size;
}

MapSharpnessAccumulator::~MapSharpnessAccumulator() = default;

void MapSharpnessAccumulator::Add(const Eigen::Vector3d& p) {
  if (!p.allFinite()) return;
  auto [it, fresh] = voxels_->map.try_emplace(Key(p, inv_), p, Moments{});
  const Eigen::Vector3d d = p - it->second.first;
  Moments& m = it->second.second;
  ++m.n;
  m.sum += d;
  m.sum_sq.noalias() += d * d.transpose();
  ++points_;
}

MapSharpness MapSharpnessAccumulator::Result() const {
  MapSharpness out;
  out.points = points_;
  std::vector<double> thickness;
  thickness.reserve(voxels_->map.size());
  for (const auto& kv : voxels_->map) {
    const Moments& m = kv.second.second;
    if (m.n < options_.min_points) continue;
    const Eigen::Vector3d mean = m.sum / m.n;
    Eigen::Matrix3d cov = m.sum_sq / m.n - mean * mean.transpose();
    cov = 0.5 * (cov + cov.transpose());
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es;
    es.computeDirect(cov, Eigen::EigenvaluesOnly);
    thickness.push_back(std::sqrt(std::max(es.eigenvalues()[0], 0.0)));
  }
  out.voxels = thickness.size();
  if (thickness.empty()) return out;
  double sum = 0.0;
  for (double t : thickness) sum += t;
  out.mean_thickness = sum / static_cast<double>(thickness.size());
  std::nth_element(thickness.begin(), thickness.begin() + static_cast<long>(thickness.size() / 2),
                   thickness.end());
  out.median_thickness = thickness[thickness.size() / 2];
  return out;
}

MapSharpness ComputeMapSharpness(const std::vector<std::vector<Eigen::Vector3d>>& clouds,
                                 const std::vector<SE3>& T_w_s,
                                 const MapSharpnessOptions& options) {
  if (clouds.size() != T_w_s.size()) {
    throw Error("ComputeMapSharpness: " + std::to_string(clouds.size()) + " clouds for " +
                std::to_string(T_w_s.size()) + " poses");
  }
  MapSharpnessAccumulator acc(options);
  for (size_t i = 0; i < clouds.size(); ++i) {
    const Eigen::Matrix3d R = T_w_s[i].R();
    for (const Eigen::Vector3d& p_s : clouds[i]) acc.Add(R * p_s + T_w_s[i].p);
  }
  return acc.Result();
}

}  // namespace fusemap::eval
