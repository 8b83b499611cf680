// Pose files a run takes beside its input: `--odometry FILE`, the lidar poses another front end
// estimated for the same scans (the front end's prediction and an odometry factor between
// consecutive key frames), and `--reference FILE`, poses used only to evaluate the run against
// (a peer system's estimate: a reference, not ground truth).
//
// Both hold one pose of the lidar (scan) frame per scan, in the file's own world frame, as KITTI
// 3x4 rows (12 values a line; the pose of scan i is line i) or TUM lines (8 values: t x y z qx qy
// qz qw), told apart by the column count of the first pose line. An odometry file in TUM form
// must stamp pose i at scan i's time (within 1 ms); a reference in TUM form may hold any poses,
// associated with the key frames by time.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "dataset.h"
#include "fusemap/core/se3.h"
#include "fusemap/core/types.h"
#include "fusemap/io/sensor_log.h"
#include "fusemap/pipeline/config.h"

namespace fusemap::pipeline {

struct ExternalPoses {
  std::string path;
  std::string format;      ///< "kitti" or "tum"
  std::vector<SE3> T_w_l;  ///< --odometry: one per scan of the log, in scan order
};

/// How far the registered key-frame steps stray from the prior's steps between the same key
/// frames (odometry_prior.lidar_spread): d = LogDecoupled(prior_step^-1 * lidar_step), in the
/// tangent of the lidar factor ([dp, dtheta], lidar frame). Without a third source (a revisit,
/// gravity) neither can be told to be the biased one where the two disagree systematically;
/// fusemap keeps the prior's mean motion there (the lidar factor's step loses the running mean
/// of d) and takes from the lidar what varies about it, with the running mean of d d^T and the
/// step's own disagreement added to its covariance, so a lidar step whose registration
/// information is far tighter than its disagreement with the prior does not outweigh the prior.
/// Where the two agree, d is small and the registration keeps its weight.
class LidarPriorSpread {
 public:
  /// A registered step and the prior's step between the same two key frames; returns their
  /// disagreement d, or nothing (and not counted) when it is not finite.
  std::optional<Vector6d> Add(const SE3& lidar_step, const SE3& prior_step);
  /// `information` of a registered step whose disagreement is `d` (covariance scale *
  /// information^-1 in the back end) with the spread so far and the step's own disagreement
  /// about the mean added to its covariance: scale * result^-1 = scale * information^-1 +
  /// Spread() + (d - Mean()) (d - Mean())^T; unchanged before the first step. Nothing when
  /// `information` (or the widened covariance) is not positive definite: the caller keeps the
  /// registration's information and counts it. Throws Error on a scale that is not finite and > 0.
  /// The back end's calibrated lidar scale later multiplies the whole widened covariance, the
  /// spread included (README, "Noise model consistency": keeping it unscaled was measured).
  std::optional<Matrix6d> Widen(const Matrix6d& information, double scale, const Vector6d& d) const;
  /// The registered step whose disagreement (Add's result) is `d` with the mean disagreement so
  /// far taken out: prior_step * (d - mean).
  SE3 Correct(const SE3& prior_step, const Vector6d& d) const;
  int count() const { return count_; }
  Vector6d Mean() const;
  Matrix6d Spread() const;

 private:
  Vector6d sum_d_ = Vector6d::Zero();
  Matrix6d sum_ = Matrix6d::Zero();
  int count_ = 0;
};

/// Reads an --odometry file for `log`. Throws InputError naming the file (and line) on a malformed
/// line, a pose count other than the log's scan count, or (TUM) a stamp that is not its scan's.
ExternalPoses ReadOdometryPrior(const std::string& path, const SensorLog& log);

/// Reads a --reference file as body poses T_w_b = T_w_l * T_b_l^-1, stamped (KITTI form: with the
/// scans' stamps, so it must hold one pose per scan). Same errors.
std::vector<StampedPose> ReadReferencePoses(const std::string& path, const SensorLog& log,
                                            const SE3& T_b_l, std::string* format = nullptr);

/// The run's notes on these inputs: the odometry prior and its factor, what the run is evaluated
/// against, and (scan folders) that the scans are not deskewed.
void AddInputNotes(const PipelineConfig& config, DatasetKind kind, const ExternalPoses* prior,
                   const std::string& reference_path, const std::string& reference_format,
                   bool log_has_ground_truth, std::vector<std::string>* notes);

}  // namespace fusemap::pipeline
