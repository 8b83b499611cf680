#include "fusemap/frontend/loop_closure.h"

#include <algorithm>
#include <cmath>
#include <string>

#include "fusemap/core/error.h"
#include "fusemap/frontend/voxel.h"
#include "fusemap/frontend/voxel_plane_map.h"

namespace fusemap::frontend {

LoopCloser::LoopCloser(const LoopClosureOptions& options) : options_(options) {
  if (!(options.search_radius > 0.0)) {
    throw ConfigError("search_radius", "must be > 0, got " + std::to_string(options.search_radius));
  }
  if (options.degeneracy_threshold < 0.0) {
    throw ConfigError("degeneracy_threshold",
                      "must be >= 0, got " + std::to_string(options.degeneracy_threshold));
  }
  if (options.drift_rate < 0.0) {
    throw ConfigError("drift_rate", "must be >= 0, got " + std::to_string(options.drift_rate));
  }
}

void LoopCloser::SetCloudSource(CloudSource source) {
  if (!frames_.empty()) {
    throw Error("LoopCloser::SetCloudSource: must be set before the first key frame");
  }
  cloud_source_ = std::move(source);
}

std::vector<Eigen::Vector3d> LoopCloser::SubmapPoints(int i) const {
  const Frame& f = frames_[static_cast<size_t>(i)];
  if (!cloud_source_ || !f.points.empty()) return f.points;
  return VoxelDownsample(*cloud_source_(i), options_.submap_voxel * 0.2);
}

std::vector<Eigen::Vector3d> LoopCloser::SourcePoints(int i) const {
  const Frame& f = frames_[static_cast<size_t>(i)];
  if (!cloud_source_ || !f.source.empty()) return f.source;
  return VoxelDownsample(*cloud_source_(i), options_.source_voxel);
}

void LoopCloser::AddKeyFrame(int id, const std::vector<Eigen::Vector3d>& points_l,
                             double path_length) {
  Add(id, points_l, path_length);
}

void LoopCloser::AddKeyFrame(int id, const CloudPoints& points_l, double path_length) {
  Add(id, points_l, path_length);
}

template <class Point>
void LoopCloser::Add(int id, const std::vector<Point>& points_l, double path_length) {
  if (id != static_cast<int>(frames_.size())) {
    throw Error("LoopCloser::AddKeyFrame: id " + std::to_string(id) + " is not the next (" +
                std::to_string(frames_.size()) + ")");
  }
  Frame f;
  // Dense enough that a submap voxel collects the points of a plane fit.
  f.points = VoxelDownsample(points_l, options_.submap_voxel * 0.2);
  f.source = VoxelDownsample(points_l, options_.source_voxel);
  f.descriptor = MakeScanContext(points_l, options_.scan_context);
  f.path = path_length;
  if (cloud_source_ && !frames_.empty()) {
    // Only the newest key frame keeps its points; the source has the older ones.
    std::vector<Eigen::Vector3d>().swap(frames_.back().points);
    std::vector<Eigen::Vector3d>().swap(frames_.back().source);
  }
  if (frames_.empty()) ring_len_ = static_cast<size_t>(f.descriptor.ring_key.size());
  paths_.push_back(f.path);
  ring_keys_.insert(ring_keys_.end(), f.descriptor.ring_key.data(),
                    f.descriptor.ring_key.data() + ring_len_);
  frames_.push_back(std::move(f));
}

bool LoopCloser::Verify(int from, int to, const SE3& T_guess, const std::vector<SE3>& T_w_l,
                        LoopClosure* out) {
  ++stats_.candidates;
  VoxelPlaneMapOptions mo;
  mo.voxel_size = options_.submap_voxel;
  VoxelPlaneMap submap(mo);
  const SE3 T_from_w = T_w_l[static_cast<size_t>(from)].Inverse();
  const int n = static_cast<int>(frames_.size());
  for (int i = std::max(0, from - options_.submap_half_width);
       i <= std::min(n - 1, from + options_.submap_half_width); ++i) {
    // Only frames well before `to`: the submap must not contain the new frame's own past.
    if (frames_[static_cast<size_t>(to)].path - frames_[static_cast<size_t>(i)].path <
        0.5 * options_.min_path_separation) {
      continue;
    }
    const SE3 T_from_i = T_from_w * T_w_l[static_cast<size_t>(i)];
    std::vector<Eigen::Vector3d> pts = SubmapPoints(i);
    for (auto& p : pts) p = T_from_i * p;
    submap.Add(submap.Accumulate(pts));
  }
  submap.Update();
  RegistrationOptions ro = options_.registration;
  ro.degeneracy_threshold = options_.degeneracy_threshold;
  SE3 T = T_guess;
  RegistrationResult res;
  const std::vector<Eigen::Vector3d> source = SourcePoints(to);
  for (double gate : {3.0, 1.5, 0.75, 0.4}) {
    ro.max_correspondence_distance = gate;
    res = RegisterPointToPlane(source, submap, T, ro);
    if (!res.usable) break;
    T = res.T_target_source;
  }
  if (!res.usable) {
    ++stats_.rejected_registration;
    return false;
  }
  if (res.fitness > options_.max_fitness) {
    ++stats_.rejected_fitness;
    return false;
  }
  if (res.overlap < options_.min_overlap) {
    ++stats_.rejected_overlap;
    return false;
  }
  // The verified pose of `to` against its current estimate: a look-alike place elsewhere
  // registers just as well, but lands further away than the drift allows.
  const double path =
      frames_[static_cast<size_t>(to)].path - frames_[static_cast<size_t>(from)].path;
  const Eigen::Vector3d p_verified = (T_w_l[static_cast<size_t>(from)] * T).p;
  const double offset = (p_verified - T_w_l[static_cast<size_t>(to)].p).norm();
  if (offset > options_.search_radius + options_.drift_rate * path) {
    ++stats_.rejected_drift;
    return false;
  }
  out->from = from;
  out->to = to;
  out->T_from_to = T;
  out->information = res.information;
  out->fitness = res.fitness;
  out->overlap = res.overlap;
  ++stats_.accepted;
  return true;
}

std::vector<LoopClosure> LoopCloser::Detect(int id, const std::vector<SE3>& T_w_l) {
  std::vector<LoopClosure> loops;
  if (id < 0 || id >= static_cast<int>(frames_.size()) || T_w_l.size() < frames_.size()) {
    throw Error("LoopCloser::Detect: key frame " + std::to_string(id) + " with " +
                std::to_string(T_w_l.size()) + " poses for " + std::to_string(frames_.size()) +
                " key frames");
  }
  const Frame& cur = frames_[static_cast<size_t>(id)];
  const Eigen::Vector3d p_cur = T_w_l[static_cast<size_t>(id)].p;
  // Distance candidate: the nearest old key frame within the radius.
  int best = -1;
  double best_d = options_.search_radius;
  for (int j = 0; j < id; ++j) {
    if (cur.path - paths_[static_cast<size_t>(j)] < options_.min_path_separation) continue;
    const double d = (T_w_l[static_cast<size_t>(j)].p - p_cur).norm();
    if (d < best_d) {
      best_d = d;
      best = j;
    }
  }
  if (best >= 0) {
    LoopClosure lc;
    lc.source = LoopSource::kDistance;
    const SE3 guess = T_w_l[static_cast<size_t>(best)].Inverse() * T_w_l[static_cast<size_t>(id)];
    if (Verify(best, id, guess, T_w_l, &lc)) {
      loops.push_back(lc);
      return loops;
    }
  }
  if (!options_.use_scan_context) return loops;
  // Scan Context candidates: old key frames the drift could have displaced beyond the radius
  // (within radius + drift_rate * path of the estimate), ranked by ring key.
  std::vector<std::pair<double, int>> ranked;
  for (int j = 0; j < id; ++j) {
    const double path = cur.path - paths_[static_cast<size_t>(j)];
    if (path < options_.min_path_separation) continue;
    const double bound = options_.search_radius + options_.drift_rate * path;
    if ((T_w_l[static_cast<size_t>(j)].p - p_cur).norm() > bound) continue;
    if (options_.drift_rate * path <= 0.0) continue;
    const Eigen::Map<const Eigen::VectorXf> key(&ring_keys_[static_cast<size_t>(j) * ring_len_],
                                                static_cast<Eigen::Index>(ring_len_));
    ranked.emplace_back((key - cur.descriptor.ring_key).norm(), j);
  }
  // Only the best few are examined: a partial sort keeps the cost near linear.
  const size_t examined =
      std::min(ranked.size(), static_cast<size_t>(std::max(0, options_.scan_context_candidates)));
  std::partial_sort(ranked.begin(), ranked.begin() + static_cast<std::ptrdiff_t>(examined),
                    ranked.end());
  int sc_best = -1;
  ScanContextMatch sc_match;
  for (size_t k = 0; k < examined; ++k) {
    const int j = ranked[k].second;
    const ScanContextMatch m =
        CompareScanContexts(cur.descriptor, frames_[static_cast<size_t>(j)].descriptor);
    if (m.distance < sc_match.distance) {
      sc_match = m;
      sc_best = j;
    }
  }
  if (sc_best >= 0 && sc_best != best && sc_match.distance < options_.scan_context_threshold) {
    LoopClosure lc;
    lc.source = LoopSource::kScanContext;
    lc.scan_context_distance = sc_match.distance;
    const SE3 guess(Eigen::Quaterniond(Eigen::AngleAxisd(sc_match.yaw, Eigen::Vector3d::UnitZ())),
                    Eigen::Vector3d::Zero());
    if (Verify(sc_best, id, guess, T_w_l, &lc)) loops.push_back(lc);
  }
  return loops;
}

}  // namespace fusemap::frontend
