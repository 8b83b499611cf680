// Loop closure: candidates by distance on the current pose estimate, and by Scan Context when
// the drift since the candidate may exceed the search radius; every candidate is verified by
// registering the new key frame against a submap around the old one (fitness, overlap, and the
// correction staying within the drift the path length allows) before it becomes an edge.
#pragma once

#include <Eigen/Core>
#include <functional>
#include <vector>

#include "fusemap/core/se3.h"
#include "fusemap/frontend/cloud_points.h"
#include "fusemap/frontend/registration.h"
#include "fusemap/frontend/scan_context.h"

namespace fusemap::frontend {

struct LoopClosureOptions {
  double search_radius = 10.0;        ///< distance candidates [m], on the current estimate
  double min_path_separation = 50.0;  ///< driven between the two key frames [m]
  /// The estimate may be off by drift_rate * path length (plus search_radius): a candidate
  /// whose verified position lies further from the estimate is rejected as a look-alike.
  double drift_rate = 0.03;
  bool use_scan_context = true;
  double scan_context_threshold = 0.25;  ///< accepted descriptor distance
  int scan_context_candidates = 3;       ///< best ring-key matches examined
  ScanContextOptions scan_context;
  int submap_half_width = 3;  ///< key frames either side of the candidate in its submap
  double submap_voxel = 1.0;  ///< [m]
  double source_voxel = 1.0;  ///< [m]
  double max_fitness = 0.08;  ///< RMS point-to-plane distance of inliers [m]
  double min_overlap = 0.4;   ///< inlier fraction of the new key frame's points
  /// RegistrationOptions::degeneracy_threshold of the verification: a forward-only view of a
  /// corridor or a wall registers in the directions it constrains (the guess kept in the others,
  /// with no information there) instead of sliding and failing to converge. 0: off.
  double degeneracy_threshold = 0.01;
  RegistrationOptions registration;
};

enum class LoopSource { kDistance, kScanContext };

/// A verified loop: the relative pose of key frame `to` (new) in key frame `from` (old).
struct LoopClosure {
  int from = -1;
  int to = -1;
  SE3 T_from_to;
  Matrix6d information = Matrix6d::Zero();  ///< tangent as in RegistrationResult
  double fitness = 0.0;
  double overlap = 0.0;
  LoopSource source = LoopSource::kDistance;
  double scan_context_distance = 1.0;
};

/// Why candidates were turned down (counts over the detector's life).
struct LoopStats {
  int candidates = 0;
  int accepted = 0;
  int rejected_registration = 0;  ///< not usable
  int rejected_fitness = 0;
  int rejected_overlap = 0;
  int rejected_drift = 0;  ///< verified pose too far from the estimate for the path driven
};

class LoopCloser {
 public:
  explicit LoopCloser(const LoopClosureOptions& options = {});

  /// Where the points of key frame `id` come from when the closer does not keep them: the same
  /// points (lidar frame) that AddKeyFrame was given, e.g. a KeyFrameCloudStore's Points, read in
  /// place.
  using CloudSource = std::function<SharedCloud(int id)>;
  /// With a source (set before the first AddKeyFrame, Error otherwise) the closer keeps only the
  /// descriptor and path length of each key frame, plus the points of the newest; verification
  /// asks the source for the submap's key frames. Results are the same as without it.
  void SetCloudSource(CloudSource source);

  /// Adds key frame `id` (ids consecutive from 0): its points (lidar frame, deskewed) and the
  /// path length driven up to it.
  void AddKeyFrame(int id, const std::vector<Eigen::Vector3d>& points_l, double path_length);
  /// The same from a stored cloud's records, read in place (the same results as from their
  /// Vector3d copy).
  void AddKeyFrame(int id, const CloudPoints& points_l, double path_length);

  /// Looks for loops of key frame `id` against older ones, with T_w_l the current (possibly
  /// optimized) estimates of all key frames added so far. Returns the verified loops (at most
  /// one per source).
  std::vector<LoopClosure> Detect(int id, const std::vector<SE3>& T_w_l);

  const LoopStats& stats() const { return stats_; }
  size_t size() const { return frames_.size(); }

 private:
  struct Frame {
    std::vector<Eigen::Vector3d> points;  ///< submap_voxel-downsampled, lidar frame
    std::vector<Eigen::Vector3d> source;  ///< source_voxel-downsampled
    ScanContext descriptor;
    double path = 0.0;
  };
  template <class Point>
  void Add(int id, const std::vector<Point>& points_l, double path_length);
  bool Verify(int from, int to, const SE3& T_guess, const std::vector<SE3>& T_w_l,
              LoopClosure* out);
  std::vector<Eigen::Vector3d> SubmapPoints(int i) const;
  std::vector<Eigen::Vector3d> SourcePoints(int i) const;

  LoopClosureOptions options_;
  CloudSource cloud_source_;
  std::vector<Frame> frames_;
  // Contiguous copies of what every query scans over all key frames.
  std::vector<double> paths_;
  std::vector<float> ring_keys_;  ///< ring_len_ per key frame
  size_t ring_len_ = 0;
  LoopStats stats_;
};

}  // namespace fusemap::frontend
