// Lidar odometry: each scan deskewed, downsampled and registered against a voxel plane map of the
// recent key frames; key frames every `keyframe_distance` metres or `keyframe_angle_deg`.
// Results are values: one OdometryStep per scan, the key frames, the warning counts.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <deque>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "fusemap/core/se3.h"
#include "fusemap/core/types.h"
#include "fusemap/frontend/cloud_points.h"
#include "fusemap/frontend/deskew.h"
#include "fusemap/frontend/registration.h"
#include "fusemap/frontend/voxel_plane_map.h"

namespace fusemap::frontend {

struct OdometryOptions {
  bool deskew = true;
  /// Scans without per-point times get them from the azimuth (KITTI .bin: clockwise, stamp when
  /// facing forward); when false such scans are not deskewed.
  bool azimuth_times = true;
  bool clockwise = true;
  double sweep_period_s = 0.1;
  double min_range = 3.0;    ///< [m] drops the vehicle's own returns
  double max_range = 100.0;  ///< [m]
  /// Elevation calibration of a spinning lidar [deg]: every point is re-projected with its
  /// elevation raised by this (range and azimuth kept) before anything else uses it
  /// (ElevationShift; EstimateElevationOffset finds it from the data). 0: points as given.
  double elevation_offset_deg = 0.0;
  double map_voxel = 1.0;            ///< voxel size of the local map [m]
  double source_voxel = 1.5;         ///< downsampling of the registered scan [m]
  double keyframe_voxel = 0.5;       ///< downsampling of the points kept with a key frame [m]
  double keyframe_distance = 2.0;    ///< [m]
  double keyframe_angle_deg = 10.0;  ///< [deg]
  int local_map_keyframes = 20;      ///< key frames in the local map
  /// false: a key frame's points are not kept but handed out in the step that made it
  /// (OdometryStep::keyframe_points, e.g. for a KeyFrameCloudStore); the key frames keep pose,
  /// information and stamp, so memory no longer grows with the clouds of the drive.
  bool keep_keyframe_points = true;
  int map_min_points = 5;  ///< points a map voxel needs to become a plane
  /// Adaptive correspondence gate: 3 sigma of the model deviation (prediction vs result, as a
  /// point displacement at max_range, or at map_voxel_per_range x the first scan's median range
  /// when smaller and adapt_to_scan), `initial_threshold` until a few scans have moved and never
  /// more.
  double initial_threshold = 2.0;  ///< [m]
  double min_threshold = 0.1;      ///< [m]
  double min_motion = 0.1;         ///< scans moving less do not update the gate [m]
  int min_points = 100;            ///< fewer source points: the scan is skipped
  /// A result further than this from the hypothesis it started from is not trusted (skipped,
  /// counted).
  double max_jump_translation = 3.0;  ///< [m]
  double max_jump_rotation_deg = 15.0;
  /// Scale awareness: a sparse scan (fewer than 10 x target_source_points valid points) whose
  /// downsampled cloud keeps fewer than `target_source_points`
  /// is downsampled again with smaller voxels (down to min_source_voxel), and the local map's
  /// voxel follows the first scan's size (its median range / map_voxel_per_range, at most
  /// map_voxel), so a 5k-point handheld scan needs no settings of its own; dense scans (KITTI)
  /// keep source_voxel and map_voxel. Likewise min_range shrinks to a fraction of the median
  /// range when it would drop more than half of the scan. false: the voxels and ranges as set.
  bool adapt_to_scan = true;
  int target_source_points = 1500;
  double min_source_voxel = 0.2;      ///< [m]
  double map_voxel_per_range = 10.0;  ///< median range / this = largest map voxel [m]
  /// When the registration from the prediction fails, it is retried wider before the scan is
  /// skipped: a doubled gate, from the last pose without motion, and a yaw search of
  /// +-retry_yaw_step_deg multiples up to retry_yaw_max_deg about the sensor's z axis, each
  /// refined at the normal gate; the hypothesis with the most inliers wins when its overlap is
  /// at least retry_min_overlap.
  bool retry = true;
  double retry_yaw_step_deg = 10.0;
  double retry_yaw_max_deg = 30.0;
  double retry_min_overlap = 0.3;
  /// A registration from the prediction that holds but overlaps less than this and moved more
  /// than a third of the jump gates from the prediction also competes with the other hypotheses
  /// (kept when none has clearly more inliers).
  double retry_below_overlap = 0.5;
  /// A registration from the prediction that holds but moved more than this from it in
  /// translation [m] is checked against a rotation-first solve: the rotation alone from the
  /// prediction (its translation kept), then the full pose from there. That result replaces the
  /// first when it has clearly (5 %) more inliers: a prediction off in rotation (a hand-held
  /// sensor turning unevenly) otherwise settles in a minimum slid along a weakly constrained
  /// direction. When the first solve fails, the rotation-first solve is one of the retried
  /// hypotheses. Only for the motion model's prediction (not a prior's). 0: off.
  double rotation_first_distance = 0.3;
  /// Kernel scale the full solve after the rotation starts at [m] (a refinement in the basin
  /// of the rotated prediction rather than the wide annealing of the first solve).
  double rotation_first_kernel = 0.2;
  /// The rotation-first solve only when each of the last five tracked scans moved less than
  /// this [m]: a sensor moving little between scans, whose prediction is off mostly in rotation
  /// (a vehicle 6 m per scan is off in translation, where fixing it would mislead the rotation).
  double rotation_first_max_step = 1.0;
  /// After this many failed scans in a row the local map is started anew at the prediction (a
  /// new segment; counted). 0: never.
  int max_failures_before_reset = 3;
  /// With a prior (Process given T_prior_l): a scan whose registration and retries all fail is
  /// placed by the prior's motion since the last placed scan instead of being skipped, and
  /// becomes a key frame (KeyFrame::placed_by_prior) whose points join the local map, so the
  /// next scans register against it; nothing of the registration goes into its information.
  /// Counted apart (OdometryWarnings::placed_by_prior), never as registered. false: such a
  /// scan is skipped as without a prior (and after max_failures_before_reset a new segment).
  bool place_by_prior = true;
  /// With a prior: the standard deviations of its motion between scans, per axis ([m], [deg]).
  /// A registration (or retry) whose deviation from the prior's prediction lies beyond the
  /// 99.9 % chi-square bound of 6 degrees of freedom under them is not accepted
  /// (kImplausibleJump): the prior's own noise cannot explain it, so the registration settled
  /// in a wrong minimum. 0: only the jump gates above.
  double prior_sigma_translation = 0.0;
  double prior_sigma_rotation_deg = 0.0;
  /// Degeneracy-aware registration (RegistrationOptions::degeneracy_threshold, which this
  /// sets): directions the scan's geometry constrains less than this keep the prediction (from
  /// the prior when Process is given one, else from the motion model) and the key frame's
  /// information there is only the prediction's: the motion model's deviation (a third of the
  /// correspondence gate) without a prior, nothing (kPriorDegenerateSigma) with one, so the
  /// prior or the IMU decides there. 0: off.
  double degeneracy_threshold = 0.0;
  RegistrationOptions registration;
  /// IMU use: rotation of the prediction and of the deskew from the gyro (samples passed to
  /// Process), carried into the lidar frame by T_b_l.
  bool use_imu = false;
  /// The gyro for the deskew's rotation only; the prediction stays constant velocity.
  bool use_imu_for_deskew = false;
  /// Whether Process reads the IMU samples it is given (the prediction or the deskew).
  bool ReadsImu() const { return use_imu || use_imu_for_deskew; }
  /// Re-deskews of a registered scan with its own motion: the deskew above takes the rate of
  /// the last step (or the gyro's rotation with the last step's velocity), so a sweep whose
  /// rate changed is bent and that step's registration error becomes the next sweep's bend.
  /// Each iteration deskews the scan's points again with the constant rate of the step just
  /// registered (T_last^-1 T_registered over the scan interval; with the gyro, its rotation and
  /// that step's velocity) and refines the registration from the converged pose; the key
  /// frame keeps the last deskew. A refinement that is not accepted keeps the pose before it.
  /// 0: the points as first deskewed (no extra registration). 0 .. 3.
  int deskew_iterations = 0;
  SE3 T_b_l;
  /// The gyro bias subtracted wherever the gyro is read (body frame) [rad/s]; with
  /// estimate_gyro_bias, the start of the estimate.
  Eigen::Vector3d gyro_bias = Eigen::Vector3d::Zero();
  /// With the gyro read (ReadsImu), its bias estimated as the scans go: after each tracked scan,
  /// the rotation the gyro integrates over the step against the one the registration found,
  /// per second, in the body frame, is the bias left in the gyro; the estimate moves by that over
  /// the number of such steps so far, at most gyro_bias_window: the mean of the steps so far,
  /// then an average that weighs each new step by 1 / gyro_bias_window (about the last window's
  /// steps, 10 s at 10 Hz for 100). A step whose two rotations differ by more than 1 deg (a
  /// failed registration, a jump) is not used.
  bool estimate_gyro_bias = false;
  int gyro_bias_window = 100;
};

enum class ScanStatus {
  kInitialized,  ///< first usable scan: defines the map frame
  kTracked,      ///< registered
  kSkipped,      ///< not used; `warning` says why, the pose is the prediction, nothing jumped
  /// Not registered (`warning` says why) but placed at the prior's prediction as a key frame
  /// (OdometryOptions::place_by_prior).
  kPlacedByPrior,
};

enum class ScanWarning {
  kNone,
  kNoFinitePoints,      ///< empty or all non-finite / out of range
  kTooFewPoints,        ///< fewer than min_points after downsampling
  kStampNotIncreasing,  ///< t_ns not after the previous scan
  kRegistrationFailed,  ///< not converged / too few correspondences / non-finite
  kImplausibleJump,     ///< result too far from the prediction
  kNewSegment,          ///< failed again: the local map starts anew from this scan's prediction
};
const char* ToString(ScanWarning w);

struct OdometryStep {
  ScanStatus status = ScanStatus::kSkipped;
  ScanWarning warning = ScanWarning::kNone;
  int64_t t_ns = 0;
  SE3 T_w_l;   ///< the estimate (the prediction when skipped)
  SE3 T_pred;  ///< the prediction it started from
  RegistrationResult registration;
  bool keyframe = false;
  int keyframe_id = -1;
  /// With keep_keyframe_points false, the points of the key frame this scan made (KeyFrame::
  /// points), moved out of the odometry, which keeps none; empty otherwise (then they are in
  /// keyframes()).
  CloudPoints keyframe_points;
  size_t num_input = 0;    ///< points in the scan
  size_t num_dropped = 0;  ///< non-finite or out of range
  size_t num_source = 0;   ///< registered (downsampled) points
  double threshold = 0.0;  ///< correspondence gate used [m]
  /// Directions the registration left at the prediction (registration.degenerate_directions).
  int num_degenerate = 0;
  double source_voxel = 0.0;    ///< downsampling of the registered scan used [m]
  bool retried = false;         ///< registered only by a wider retry
  bool rotation_first = false;  ///< the rotation-first solve replaced the first result
  int segment = 0;              ///< local-map segment the scan belongs to
};

struct KeyFrame {
  int id = 0;
  int64_t t_ns = 0;
  SE3 T_w_l;  ///< odometry estimate
  /// Deskewed, lidar frame, keyframe_voxel-downsampled: the cloud store's layout, so that it can
  /// take them as they are (OdometryStep::keyframe_points). Empty with keep_keyframe_points false.
  CloudPoints points;
  /// Registration information of this key frame against the local map, in the tangent of the
  /// relative pose T_prev_this (see RegistrationResult); zero for the first.
  Matrix6d information = Matrix6d::Zero();
  SE3 T_prev_this;  ///< odometry relative pose from the previous key frame
  /// Segment of the local map (0 at the start); the first key frame of a later segment is placed
  /// at the prediction only, its `information` a weak default (see kNewSegmentInformation).
  int segment = 0;
  /// Placed by the prior's relative motion, not registered: `information` is the weak
  /// NewSegmentInformation(), and the back end takes the prior's odometry factor alone.
  bool placed_by_prior = false;
};

struct OdometryWarnings {
  int no_finite_points = 0;
  int too_few_points = 0;
  int stamp_not_increasing = 0;
  int registration_failed = 0;
  int implausible_jump = 0;
  size_t dropped_points = 0;  ///< non-finite or out-of-range points over all scans
  int segments = 0;        ///< local maps started (1 + re-initialisations after repeated failures)
  int recovered = 0;       ///< scans registered only by a wider retry
  int degenerate = 0;      ///< tracked scans with at least one degenerate direction (not skipped)
  int rotation_first = 0;  ///< scans whose rotation-first solve replaced the first result
  /// Scans skipped: the counts above (a scan that starts a new segment is counted as well:
  /// its pose is only the prediction).
  int new_segment = 0;
  /// Scans placed by the prior, not registered (place_by_prior): neither skipped nor tracked.
  int placed_by_prior = 0;
  int total() const {
    return no_finite_points + too_few_points + stamp_not_increasing + registration_failed +
           implausible_jump + new_segment;
  }
  /// (short key, count) for every reason, in ScanWarning order: "no_finite_points",
  /// "too_few_points", "stamp_not_increasing", "registration_failed", "implausible_jump",
  /// "new_segment".
  std::vector<std::pair<std::string, int>> ByReason() const;
};

class LidarOdometry {
 public:
  /// Throws ConfigError on a non-positive voxel, distance or count.
  explicit LidarOdometry(const OdometryOptions& options = {}, const SE3& T_w_l0 = SE3());

  /// One scan; `imu` holds the samples from the previous scan's stamp to this scan's end (used
  /// only when options.use_imu). `T_prior_l`, when given, is this scan's lidar pose from another
  /// odometry source (in that source's own frame): the prediction is then the source's motion
  /// since the last scan this odometry placed, instead of constant velocity or the gyro.
  OdometryStep Process(const LidarScan& scan, SampleSpan<ImuSample> imu = {},
                       const SE3* T_prior_l = nullptr);

  const std::vector<KeyFrame>& keyframes() const { return keyframes_; }
  const OdometryWarnings& warnings() const { return warnings_; }
  const VoxelPlaneMap& local_map() const { return map_; }
  const OdometryOptions& options() const { return options_; }
  /// The gyro bias the front end subtracts now (estimate_gyro_bias: its estimate) [rad/s].
  const Eigen::Vector3d& gyro_bias() const { return gyro_bias_; }

 private:
  /// A scan's valid points (finite, within range), deskewed, and their intensities.
  struct ScanPoints {
    std::vector<Eigen::Vector3d> pts;
    std::vector<float> intensity;
    /// With deskew_iterations > 0 and the scan deskewed: the points before the deskew and
    /// their times, and the sweep's time extremes (empty otherwise).
    std::vector<Eigen::Vector3d> raw;
    std::vector<float> t;
    float tmin = 0.f, tmax = 0.f;
  };
  /// This scan's prediction (T_w_l0 for the first): constant velocity, the gyro's rotation when
  /// asked, the prior's motion since the last placed scan when given.
  SE3 Predict(double dt, SampleSpan<ImuSample> imu, const SE3* T_prior_l) const;
  /// The valid points of `scan`, each deskewed to the scan stamp as it is written when the
  /// options ask for it and the points have times (given or from the azimuth), except for the
  /// first scan, which defines the map.
  void ValidPoints(const LidarScan& scan, SampleSpan<ImuSample> imu, ScanPoints* sp) const;
  /// The lidar's motion over the sweep [tmin, tmax] about t_ns: constant velocity v_l,
  /// omega_l, or the gyro's rotation with v_l.
  SweepMotion Sweep(SampleSpan<ImuSample> imu, int64_t t_ns, float tmin, float tmax,
                    const Eigen::Vector3d& v_l, const Eigen::Vector3d& omega_l) const;
  /// deskew_iterations times: sp's points deskewed again with the rate of the step to the
  /// registered pose (over dt), the registration refined from there (Refine).
  void Redeskew(SampleSpan<ImuSample> imu, double dt, int64_t t_ns, bool from_prior, ScanPoints* sp,
                OdometryStep* step);
  /// The registration refined from its own result with `source` (a re-deskewed scan) at the
  /// step's gate; replaces step->registration when it is accepted (true).
  bool Refine(const std::vector<Eigen::Vector3d>& source, bool from_prior, OdometryStep* step);
  /// estimate_gyro_bias: one step's update from the gyro's rotation over [last_t_ns_, +dt] and
  /// the registered motion from T_last_.
  void UpdateGyroBias(SampleSpan<ImuSample> imu, double dt, const SE3& T_registered);
  /// The first usable scan: the map's voxel from its size (adapt_to_scan), the first segment.
  void Initialize(const ScanPoints& sp, const SE3* T_prior_l, int64_t t_ns, OdometryStep* step);
  /// A scan not registered: skipped, or (after max_failures_before_reset) a new segment.
  OdometryStep Failed(ScanWarning failed, const ScanPoints& sp, const SE3* T_prior_l, int64_t t_ns,
                      OdometryStep step);
  /// A scan not registered, placed at the prior's prediction as a key frame (place_by_prior).
  void PlaceByPrior(ScanWarning failed, const ScanPoints& sp, double dt, const SE3* T_prior_l,
                    int64_t t_ns, OdometryStep* step);
  /// A registered scan: the gate's statistics, the motion model, a key frame when due.
  void Accept(const ScanPoints& sp, double dt, const SE3* T_prior_l, int64_t t_ns,
              OdometryStep* step);
  /// The motion model and the last pose (and prior pose) after a scan placed at T_w_l.
  void Moved(const SE3& T_w_l, double dt, const SE3* T_prior_l, int64_t t_ns);
  double Threshold() const;
  /// Downsampled source points (adaptive voxel when adapt_to_scan); sets step->source_voxel.
  std::vector<Eigen::Vector3d> Source(const std::vector<Eigen::Vector3d>& pts,
                                      OdometryStep* step) const;
  /// min_range for this scan (adapt_to_scan: shrunk when it would drop most of the scan).
  double MinRange(const LidarScan& scan) const;
  /// The registration from the prediction and, when it fails, the wider retries (from_prior:
  /// from the prior's prediction only, turned about z); the warning when none is accepted
  /// (kNone otherwise).
  ScanWarning Register(const std::vector<Eigen::Vector3d>& source, bool from_prior,
                       OdometryStep* step);
  /// The retries of a registration from the prediction that failed (`first`) or holds but
  /// overlaps poorly far from it; the warning when none is accepted (kNone otherwise).
  ScanWarning Retry(const std::vector<Eigen::Vector3d>& source, const RegistrationOptions& ro,
                    bool from_prior, ScanWarning first, bool rotation_first, OdometryStep* step);
  /// The retries' starts: the prediction and, without a prior, the last step repeated and the
  /// last pose (near-duplicates dropped).
  std::vector<SE3> RetryStarts(bool from_prior, const SE3& T_pred) const;
  /// The rotation-first check of a first result that holds (see rotation_first_distance);
  /// true when it replaced step->registration.
  bool RotationFirst(const std::vector<Eigen::Vector3d>& source, const RegistrationOptions& ro,
                     OdometryStep* step);
  /// The rotation alone from T_pred, then the full pose from there at rotation_first_kernel.
  RegistrationResult RotationFirstSolve(const std::vector<Eigen::Vector3d>& source,
                                        const RegistrationOptions& ro, const SE3& T_pred) const;
  /// Starts a new local map at `T_w_l` with this scan's points as its first key frame.
  void StartSegment(const std::vector<Eigen::Vector3d>& pts, const std::vector<float>& intensity,
                    const SE3& T_w_l, int64_t t_ns, OdometryStep* step);
  /// A key frame at T_w_l, its points downsampled into it (or, keep_keyframe_points false,
  /// into step->keyframe_points), all of them into the local map; marks the step.
  void AddKeyFrame(const std::vector<Eigen::Vector3d>& points_l,
                   const std::vector<float>& intensity, const SE3& T_w_l, int64_t t_ns,
                   const Matrix6d& information, OdometryStep* step);

  OdometryOptions options_;
  SE3 T_w_l0_;
  VoxelPlaneMap map_;
  std::deque<VoxelContribution> map_keyframes_;
  std::vector<KeyFrame> keyframes_;
  OdometryWarnings warnings_;
  bool initialized_ = false;
  int64_t last_t_ns_ = 0;
  SE3 T_last_;
  std::optional<SE3> prior_last_;  ///< the prior source's pose of the scan placed at T_last_
  Eigen::Vector3d v_l_ = Eigen::Vector3d::Zero();      ///< lidar velocity in its own frame [m/s]
  Eigen::Vector3d omega_l_ = Eigen::Vector3d::Zero();  ///< [rad/s]
  bool has_velocity_ = false;
  Eigen::Vector3d gyro_bias_ = Eigen::Vector3d::Zero();  ///< in use (options_.gyro_bias at first)
  int gyro_bias_steps_ = 0;                              ///< steps in the estimate so far
  SE3 last_step_;                    ///< motion of the last tracked scan from the scan before
  std::deque<double> recent_steps_;  ///< translation of the last five tracked scans [m]
  double deviation_sq_sum_ = 0.0;
  int deviation_count_ = 0;
  double gate_range_ = 0.0;  ///< range the gate's rotation part is taken at [m]
  int consecutive_failures_ = 0;
  int segment_ = 0;
};

/// Sigma [m] of the key-frame information in degenerate directions when a prior gave the
/// prediction: effectively none (the prior's own factor carries it), still invertible.
inline constexpr double kPriorDegenerateSigma = 100.0;

/// Information of the first key frame of a new segment relative to the previous key frame: the
/// prediction only, 1 m and 5 deg (1 sigma) in [dp, dtheta].
Matrix6d NewSegmentInformation();

}  // namespace fusemap::frontend
