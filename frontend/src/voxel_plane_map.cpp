#include "fusemap/frontend/voxel_plane_map.h"

#include <tbb/parallel_for.h>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <limits>
#include <nanoflann.hpp>
#include <string>

#include "fusemap/core/error.h"

namespace fusemap::frontend {

// nanoflann's view of the plane targets: their means.
struct VoxelPlaneMap::Index {
  struct Adaptor {
    // The vector's buffer, not the vector: the buffer survives a move of the map.
    const PlaneTarget* data;
    size_t size;
    size_t kdtree_get_point_count() const { return size; }
    double kdtree_get_pt(size_t i, size_t dim) const { return data[i].mean[static_cast<int>(dim)]; }
    template <class Box>
    bool kdtree_get_bbox(Box&) const {
      return false;
    }
  };
  using Tree = nanoflann::KDTreeSingleIndexAdaptor<nanoflann::L2_Simple_Adaptor<double, Adaptor>,
                                                   Adaptor, 3, uint32_t>;
  Adaptor adaptor;
  Tree tree;
  explicit Index(const std::vector<PlaneTarget>& t)
      : adaptor{t.data(), t.size()},
        tree(3, adaptor, nanoflann::KDTreeSingleIndexAdaptorParams(6)) {
    tree.buildIndex();
  }
};

VoxelPlaneMap::VoxelPlaneMap(const VoxelPlaneMapOptions& options) : options_(options) {
  if (!(options.voxel_size > 0.0)) {
    throw ConfigError("voxel_size", "must be > 0, got " + std::to_string(options.voxel_size));
  }
  if (options.min_points < 3) {
    throw ConfigError("min_points",
                      "must be >= 3 to fit a plane, got " + std::to_string(options.min_points));
  }
}
VoxelPlaneMap::~VoxelPlaneMap() = default;
VoxelPlaneMap::VoxelPlaneMap(VoxelPlaneMap&&) noexcept = default;
VoxelPlaneMap& VoxelPlaneMap::operator=(VoxelPlaneMap&&) noexcept = default;

VoxelContribution VoxelPlaneMap::Accumulate(const std::vector<Eigen::Vector3d>& points) const {
  return AccumulateMoved(points, nullptr);
}

VoxelContribution VoxelPlaneMap::Accumulate(const std::vector<Eigen::Vector3d>& points,
                                            const SE3& T_w_p) const {
  return AccumulateMoved(points, &T_w_p);
}

VoxelContribution VoxelPlaneMap::AccumulateMoved(const std::vector<Eigen::Vector3d>& points,
                                                 const SE3* T_w_p) const {
  const Eigen::Matrix3d R = T_w_p ? T_w_p->R() : Eigen::Matrix3d(Eigen::Matrix3d::Identity());
  const double size = options_.voxel_size;
  const double inv = 1.0 / size;
  // Fixed chunks accumulated in parallel, merged in chunk order (deterministic sums).
  const size_t n = points.size();
  const size_t chunks = std::min<size_t>(kVoxelChunks, std::max<size_t>(1, n / 4096));
  std::vector<VoxelContribution> parts(chunks);
  tbb::parallel_for(size_t{0}, chunks, [&](size_t c) {
    const size_t lo = n * c / chunks, hi = n * (c + 1) / chunks;
    FlatKeyIndex index(hi - lo + 16);
    auto& cells = parts[c].cells;
    cells.reserve((hi - lo) / 8 + 16);
    bool inserted = false;
    for (size_t i = lo; i < hi; ++i) {
      const Eigen::Vector3d p = T_w_p ? Eigen::Vector3d(R * points[i] + T_w_p->p) : points[i];
      const Eigen::Vector3i coords = VoxelCoords(p, inv);
      const uint64_t key = PackVoxel(coords.x(), coords.y(), coords.z());
      const uint32_t slot = index.FindOrInsert(key, &inserted);
      if (inserted) cells.emplace_back(key, VoxelMoments{});
      const Eigen::Vector3d d = p - coords.cast<double>() * size;
      VoxelMoments& m = cells[slot].second;
      ++m.n;
      m.sum += d;
      m.sum_sq.noalias() += d * d.transpose();
    }
  });
  if (chunks == 1) return std::move(parts[0]);
  size_t total = 0;
  for (const auto& p : parts) total += p.cells.size();
  FlatKeyIndex index(total + 16);
  VoxelContribution c;
  c.cells.reserve(total);
  bool inserted = false;
  for (const auto& p : parts) {
    for (const auto& [key, m] : p.cells) {
      const uint32_t slot = index.FindOrInsert(key, &inserted);
      if (inserted) {
        c.cells.emplace_back(key, m);
      } else {
        VoxelMoments& t = c.cells[slot].second;
        t.n += m.n;
        t.sum += m.sum;
        t.sum_sq += m.sum_sq;
      }
    }
  }
  return c;
}

VoxelContribution VoxelPlaneMap::Coarsen(const VoxelContribution& fine, double fine_size,
                                         int factor) {
  if (!(fine_size > 0.0)) {
    throw ConfigError("fine_size", "must be > 0, got " + std::to_string(fine_size));
  }
  if (factor < 1) throw ConfigError("factor", "must be >= 1, got " + std::to_string(factor));
  auto floor_div = [factor](int a) { return a >= 0 ? a / factor : -((-a + factor - 1) / factor); };
  FlatKeyIndex index(fine.cells.size() + 16);
  VoxelContribution c;
  c.cells.reserve(fine.cells.size() / 2 + 16);
  bool inserted = false;
  for (const auto& [key, m] : fine.cells) {
    const Eigen::Vector3i f = UnpackVoxel(key);
    const Eigen::Vector3i k(floor_div(f.x()), floor_div(f.y()), floor_div(f.z()));
    const uint32_t slot = index.FindOrInsert(PackVoxel(k.x(), k.y(), k.z()), &inserted);
    if (inserted) c.cells.emplace_back(PackVoxel(k.x(), k.y(), k.z()), VoxelMoments{});
    // The fine moments are about the fine voxel's corner; d moves them to the coarse one's.
    const Eigen::Vector3d d = (f - factor * k).cast<double>() * fine_size;
    VoxelMoments& t = c.cells[slot].second;
    t.n += m.n;
    t.sum_sq += m.sum_sq + d * m.sum.transpose() + m.sum * d.transpose() +
                static_cast<double>(m.n) * d * d.transpose();
    t.sum += m.sum + static_cast<double>(m.n) * d;
  }
  return c;
}

void VoxelPlaneMap::Add(const VoxelContribution& c) {
  for (const auto& [key, m] : c.cells) {
    uint32_t slot = slots_.Find(key);
    if (slot == KeyIndex::kNone) {
      slot = static_cast<uint32_t>(voxels_.size());
      voxels_.emplace_back(key, Voxel{});
      slots_.Set(key, slot);
    }
    Voxel& v = voxels_[slot].second;
    v.m.n += m.n;
    v.m.sum += m.sum;
    v.m.sum_sq += m.sum_sq;
    v.dirty = true;
  }
}

void VoxelPlaneMap::Remove(const VoxelContribution& c) {
  for (const auto& [key, m] : c.cells) {
    const uint32_t slot = slots_.Find(key);
    if (slot == KeyIndex::kNone) continue;
    Voxel& v = voxels_[slot].second;
    v.m.n -= m.n;
    if (v.m.n <= 0) {
      if (slot + 1 != voxels_.size()) {
        voxels_[slot] = std::move(voxels_.back());
        slots_.Set(voxels_[slot].first, slot);
      }
      voxels_.pop_back();
      slots_.Erase(key);
      continue;
    }
    v.m.sum -= m.sum;
    v.m.sum_sq -= m.sum_sq;
    v.dirty = true;
  }
}

void VoxelPlaneMap::Update() {
  std::vector<std::pair<uint64_t, Voxel>*> dirty;
  for (auto& kv : voxels_) {
    if (kv.second.dirty) dirty.push_back(&kv);
  }
  const double size = options_.voxel_size;
  tbb::parallel_for(tbb::blocked_range<size_t>(0, dirty.size(), 256),
                    [&](const tbb::blocked_range<size_t>& r) {
                      for (size_t i = r.begin(); i < r.end(); ++i) {
                        const uint64_t key = dirty[i]->first;
                        Voxel& v = dirty[i]->second;
                        v.dirty = false;
                        v.planar = false;
                        if (v.m.n < options_.min_points) continue;
                        const double n = v.m.n;
                        const Eigen::Vector3d mean_local = v.m.sum / n;
                        Eigen::Matrix3d cov = v.m.sum_sq / n - mean_local * mean_local.transpose();
                        cov = 0.5 * (cov + cov.transpose());
                        Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es;
                        es.computeDirect(cov);
                        const Eigen::Vector3d ev = es.eigenvalues();  // ascending
                        if (!(ev[1] > 0.0)) continue;
                        if (std::max(ev[0], 0.0) > options_.max_flatness * ev[1]) continue;
                        v.planar = true;
                        v.plane.mean = UnpackVoxel(key).cast<double>() * size + mean_local;
                        v.plane.normal = es.eigenvectors().col(0).normalized();
                        v.plane.thickness = std::sqrt(std::max(ev[0], 0.0));
                        v.plane.n = v.m.n;
                      }
                    });
  targets_.clear();
  targets_.reserve(voxels_.size());
  for (const auto& kv : voxels_) {
    if (kv.second.planar) targets_.push_back(kv.second.plane);
  }
  index_.reset();
  if (!targets_.empty()) index_ = std::make_unique<Index>(targets_);
}

void VoxelPlaneMap::Insert(const std::vector<Eigen::Vector3d>& points) {
  Add(Accumulate(points));
  Update();
}

int VoxelPlaneMap::Nearest(const Eigen::Vector3d& p, double max_dist_sq, double* dist_sq) const {
  if (!index_) return -1;
  uint32_t idx = 0;
  double d2 = 0.0;
  nanoflann::KNNResultSet<double, uint32_t> result(1);
  result.init(&idx, &d2);
  // The search starts with the gate as its worst distance (the least value above it, as a mean
  // at exactly the gate is accepted): subtrees beyond it are pruned from the start. The nearest
  // within the gate, and the visit order, are the same as for an unbounded search.
  d2 = std::nextafter(max_dist_sq, std::numeric_limits<double>::infinity());
  index_->tree.findNeighbors(result, p.data(), nanoflann::SearchParams());
  if (result.size() == 0 || d2 > max_dist_sq) return -1;
  if (dist_sq) *dist_sq = d2;
  return static_cast<int>(idx);
}

int VoxelPlaneMap::NearestK(const Eigen::Vector3d& p, double max_dist_sq, int k, int* idx,
                            double* dist_sq) const {
  k = std::min(k, kMaxNearest);
  if (!index_ || k < 1) return 0;
  uint32_t found[kMaxNearest] = {};
  nanoflann::KNNResultSet<double, uint32_t> result(static_cast<size_t>(k));
  result.init(found, dist_sq);
  // As in Nearest: the gate is the worst distance from the start.
  dist_sq[k - 1] = std::nextafter(max_dist_sq, std::numeric_limits<double>::infinity());
  index_->tree.findNeighbors(result, p.data(), nanoflann::SearchParams());
  int count = 0;
  while (count < static_cast<int>(result.size()) && dist_sq[count] <= max_dist_sq) {
    idx[count] = static_cast<int>(found[count]);
    ++count;
  }
  return count;
}

}  // namespace fusemap::frontend
