// The key-frame factor graph: one pose block [p, q xyzw] (7, PoseManifold) and one speed-bias
// block [v, b_a, b_g] (9) per key frame, joined by a prior on the first state, lidar odometry
// (relative pose, carried from the lidar to the body frame by T_b_l), GNSS positions with the
// antenna lever arm, IMU pre-integration, loop closures (relative pose with a robust loss) and
// wheel-encoder factors (any cost function on pose_i, speed_bias_i, pose_j).
//
// Every factor type can be switched off in the configuration: factors of a switched-off type are
// kept but never enter the Ceres problem. Speed-bias blocks enter the problem only when a factor
// uses them; with the IMU switched off they are held constant at their initial values (the biases
// are then not observable, and the wheel factor reads only b_g from them).
//
// Gauge: the prior fixes it. When the prior is off and no GNSS factor is active, the first pose is
// held constant, and the report says so.
//
// The solve runs fusemap's SparseLm on the problem's blocks, manifolds, losses and constant blocks
// (config.solver.solver "fusemap", the default) or ceres::Solve ("ceres"); the ceres::Problem is
// kept in both cases for the marginal covariances.
//
// Consistency() measures chi^2 per factor type against its dimension and its redundancy
// (consistency.h). The lidar odometry, loop, IMU and wheel covariances carry a scale per type
// (SetCovarianceScale, 1 to start) that CalibrateCovarianceScales estimates from the residuals.
//
// Optimization is incremental (Optimize() warm-starts from the current states and adds the
// factors that arrived since the last call; OptimizationDue() says when N new key frames have
// arrived) or one-shot (add everything, call Optimize(SolveKind::kBatch) once). Before every solve
// each active IMU factor is re-linearized when its bias moved past the threshold.
#pragma once

#include <ceres/cost_function.h>
#include <ceres/loss_function.h>
#include <ceres/problem.h>

#include <array>
#include <deque>
#include <functional>
#include <map>
#include <memory>
#include <string>
#include <unordered_set>
#include <vector>

#include "fusemap/backend/consistency.h"
#include "fusemap/backend/factor_switches.h"
#include "fusemap/backend/solve_report.h"
#include "fusemap/backend/solver_options.h"
#include "fusemap/core/se3.h"
#include "fusemap/core/types.h"
#include "fusemap/factors/imu_factor.h"
#include "fusemap/factors/pose_manifold.h"
#include "fusemap/factors/prior_factor.h"
#include "fusemap/factors/relative_pose_factor.h"
#include "fusemap/preintegration/imu_preintegration.h"

namespace fusemap {

/// kGnc (loop factors only): graduated non-convexity with a truncated-least-squares surrogate,
/// rounds of solves with each loop's weight set between them (gated at chi2_6(0.99) = 16.81 in
/// the stated units), as PoseGraphSolveOptions::loop_gnc; the loss scale is not used.
enum class RobustLoss { kNone, kHuber, kCauchy, kGnc };

/// The settings the key-frame graph solves with by default: SolverSettings' defaults with the
/// factorization picked by fill ("auto"): Eigen's simplicial one on band-like graphs with a few
/// loops, where it beats CHOLMOD's supernodal one, and the supernodal one on long drives whose
/// many loops fill the factor in (keyframe_graph_bench).
SolverSettings KeyFrameGraphSolverSettings();

struct KeyFrameGraphConfig {
  FactorSwitches use;
  int optimize_every = 10;  ///< incremental: optimize after this many new key frames
  SolverSettings solver = KeyFrameGraphSolverSettings();
  RobustLoss loop_loss = RobustLoss::kCauchy;
  double loop_loss_scale = 1.0;                     ///< in units of the whitened residual
  RobustLoss gnss_loss = RobustLoss::kNone;         ///< on every GNSS factor
  double gnss_loss_scale = 1.0;                     ///< in units of the whitened residual
  RobustLoss wheel_loss = RobustLoss::kNone;        ///< on every wheel factor (Huber or none)
  double wheel_loss_scale = 4.0;                    ///< in units of the whitened residual
  SE3 T_b_l;                                        ///< lidar in body
  Eigen::Vector3d p_b_a = Eigen::Vector3d::Zero();  ///< GNSS antenna in body [m]
  /// The covariance calibration's gate drawn for each type's effective dimension instead of its
  /// row count (calibration_gate.h).
  bool gate_effective_dimension = false;
  /// CalibrateCovarianceScales estimates the lidar odometry's covariance per axis instead of one
  /// scale for it (LidarAxisScales; docs/math.md, "The lidar covariance per axis").
  bool calibrate_lidar_axes = false;
  /// CalibrateCovarianceScales estimates the encoder's three noise densities of the wheel
  /// factors (OdometerFactor) each on its own instead of by the wheel type's one scale
  /// (WheelNoiseScales; docs/math.md, "The encoder's densities, each calibrated").
  bool calibrate_wheel_noise = false;
  /// With calibrate_wheel_noise, the densities the log states (forward, lateral, vertical) are
  /// kept at their stated values; only the others are estimated.
  std::array<bool, 3> wheel_noise_stated = {false, false, false};
  /// Throws ConfigError naming the field when a value is out of range.
  void Validate() const;
};

/// kIncremental / kBatch solve every key frame; kWindow only the newest window_keyframes (older
/// states that share a factor with them are held at their current estimates), so its cost does
/// not grow with the drive.
enum class SolveKind { kIncremental, kBatch, kWindow };

/// The rows of a lidar odometry factor's residual, body-frame translation then rotation: the
/// axes of KeyFrameGraph::LidarAxisScales, named so in the calibration rounds ("lidar:dx", ...).
inline constexpr std::array<const char*, 6> kLidarAxisNames = {"dx", "dy", "dz", "rx", "ry", "rz"};
/// The encoder's noise densities (OdometerNoise speed, lateral, vertical), as WheelNoiseSplit
/// names them: the parts of KeyFrameGraph::WheelNoiseScales ("wheel:forward", ...).
inline constexpr std::array<const char*, 3> kWheelNoiseParts = {"forward", "lateral", "vertical"};

class KeyFrameGraph {
 public:
  explicit KeyFrameGraph(KeyFrameGraphConfig config);
  ~KeyFrameGraph();
  KeyFrameGraph(const KeyFrameGraph&) = delete;
  KeyFrameGraph& operator=(const KeyFrameGraph&) = delete;

  /// Adds a key frame with its initial state (the warm start); returns its index (0, 1, ...).
  /// Stamps must increase strictly.
  int AddKeyFrame(const NavState& initial);

  // ---- factors. Indices must name existing key frames; covariances must be positive definite
  // ---- (Error / NumericError otherwise). Each returns the factor's index.
  /// Prior on the state of key frame k: pose [dp, dtheta] and speed-bias [dv, dba, dbg].
  int AddPrior(int k, const NavState& prior, const Matrix6d& pose_covariance,
               const Matrix9d& speed_bias_covariance);
  /// Lidar odometry T_li_lj measured in the lidar frame, covariance in [dp, dtheta] of that frame.
  int AddLidarOdometry(int i, int j, const SE3& T_li_lj, const Matrix6d& covariance_l);
  // ---- lidar odometry with the front end's error of each key frame in the state
  // ---- (lidar_jitter_factor.h): a 6-vector per key frame, the step measuring between the two
  // ---- jittered poses with the step's (drift) share of the covariance only.
  /// The step T_li_lj with its drift covariance in the lidar frame (as AddLidarOdometry's).
  int AddLidarOdometryWithJitter(int i, int j, const SE3& T_li_lj, const Matrix6d& cov_step_l);
  /// The prior of the front end's error at key frame k, covariance in the lidar frame.
  int AddLidarJitterPrior(int k, const Matrix6d& cov_jitter_l);
  /// GNSS antenna position in the local ENU (= world) frame with the fix covariance [m^2], with
  /// the configured robust loss (gnss_loss).
  int AddGnss(int k, const Eigen::Vector3d& p_n, const Eigen::Matrix3d& cov_enu);
  // ---- GNSS with its slow error in the state (gnss_bias_factor.h): a 3-vector per key frame
  // ---- that carries a fix, the fix measuring antenna + error with its white part only.
  /// The fix at key frame k with the white part of its covariance (robust loss gnss_loss).
  int AddGnssWithError(int k, const Eigen::Vector3d& p_n, const Eigen::Matrix3d& cov_white);
  /// The stationary prior of the error at key frame k (the first fix of a run).
  int AddGnssErrorPrior(int k, const Eigen::Matrix3d& cov_error);
  /// The Gauss-Markov transition of the error from key frame i to j, dt_s apart.
  int AddGnssErrorLink(int i, int j, double dt_s, double tau_s, const Eigen::Matrix3d& cov_error);
  /// Every error link's correlation time from now on (the per-run GNSS noise estimate); the
  /// stationary covariances they were added with stay (their scale: SetCovarianceScale).
  void SetGnssCorrelationTime(double tau_s);
  /// The estimated GNSS error at key frame k (zero when none was added there).
  Eigen::Vector3d GnssError(int k) const;
  /// IMU pre-integration between consecutive key frames i and j.
  int AddImu(int i, int j, std::shared_ptr<ImuPreintegration> preintegration);
  /// Loop closure T_bi_bj in the body frame, with the configured robust loss.
  int AddLoopClosure(int i, int j, const RelativePoseMeasurement& measurement);
  /// Relative pose T_bi_bj of an external odometry source, body frame, no robust loss.
  int AddOdometry(int i, int j, const RelativePoseMeasurement& measurement);
  /// Called before every solve with (speed_bias_i, scale or nullptr); returns true when the
  /// factor re-integrated (e.g. OdometerFactor::RelinearizeIfNeeded).
  using Relinearize = std::function<bool(const double* speed_bias_i, const double* scale)>;
  /// Wheel-encoder factor: a cost function with parameter blocks (pose_i 7, speed_bias_i 9,
  /// pose_j 7) and optionally a 4th block of size 1, the encoder scale, shared by every wheel
  /// factor of the graph (starts at 1). Throws Error on other block sizes.
  int AddWheelFactor(int i, int j, std::unique_ptr<ceres::CostFunction> factor,
                     Relinearize relinearize = {});
  /// The estimated wheel-encoder scale (1 until a wheel factor with a scale block is solved).
  double wheel_scale() const { return wheel_scale_; }

  /// True when optimize_every key frames were added since the last optimization.
  bool OptimizationDue() const;
  /// Adds the new active factors to the problem and solves from the current states. Throws
  /// NumericError naming the factor (type, key frames) when a residual is not finite.
  SolveReport Optimize(SolveKind kind = SolveKind::kIncremental, int window_keyframes = 0);

  /// Marginal covariances of the poses of `keyframes` in [dp, dtheta] (dp in the world frame,
  /// dtheta on the right), after an optimization. Throws NumericError when Ceres cannot compute
  /// them.
  std::vector<Matrix6d> PoseCovariances(const std::vector<int>& keyframes);

  /// chi^2 per factor type over the factors in the problem, at the current states; with
  /// `redundancy`, also what the parameters leave of each type's dimension (one sparse
  /// factorization of J^T J and a few solves). Throws NumericError when J^T J cannot be factored.
  ConsistencyReport Consistency(bool redundancy = true);
  /// Scales the covariances of every factor of `type` (any but kPrior; else Error)
  /// by `scale` relative to the ones they were added with (finite, > 0; ConfigError otherwise).
  void SetCovarianceScale(FactorType type, double scale);
  double CovarianceScale(FactorType type) const;
  /// The lidar odometry factors' covariance per axis, on top of CovarianceScale(kLidar): with the
  /// covariance written P = M D M^T (M unit lower triangular over the body-frame tangent
  /// [dx, dy, dz, rx, ry, rz], D diagonal), D_i is scaled by scales[i], the variance axis i
  /// adds to what the axes before it explain; M, the registration's correlations, is kept.
  /// Finite and > 0 (ConfigError otherwise). All 1 unless set or calibrated.
  void SetLidarAxisScales(const std::array<double, 6>& scales);
  const std::array<double, 6>& LidarAxisScales() const { return lidar_axis_scales_; }
  /// The variances of the encoder's densities (forward speed, lateral, vertical) of every wheel
  /// factor that is an OdometerFactor, as scales of the ones it was made with, on top of
  /// CovarianceScale(kWheel): the factors are re-integrated with them
  /// (OdometerFactor::SetEncoderNoiseScales), so the gyro's part of their covariance stays.
  /// Finite and > 0 (ConfigError otherwise). All 1 unless set or calibrated.
  void SetWheelNoiseScales(const std::array<double, 3>& scales);
  const std::array<double, 3>& WheelNoiseScales() const { return wheel_noise_scales_; }
  /// Variance-component estimation: per round, each of `types` (SetCovarianceScale's) whose factors
  /// within the gate (chi^2 without the robust loss below the 99.9 % quantile of chi^2 of their
  /// dimension, times the type's median chi^2 over chi^2's median; the others count as
  /// outliers) keep a redundancy of at least min_redundancy and min_fraction of their
  /// dimension gets scale *= chi^2 / redundancy over them, and the whole graph is solved again
  /// (SolveKind::kBatch, appended to reports()). A type with less redundancy is left alone:
  /// its scale trades off against the others' (lidar odometry with loops only); when both
  /// lidar odometry and loops are left so, the two get one common step from their summed
  /// figures (each type's own gate) if those keep min_redundancy. With
  /// config().calibrate_lidar_axes the lidar odometry's step is taken per axis instead (each
  /// axis's rows of the whitened residual, SetLidarAxisScales) once the type passes the floors,
  /// an axis with less than min_redundancy left as it is, and CovarianceScale(kLidar) stays.
  /// With config().calibrate_wheel_noise the wheel step is taken per encoder density in the
  /// same way (each density's part of the chi^2 over its part of the redundancy,
  /// SetWheelNoiseScales), and CovarianceScale(kWheel) stays.
  /// Stops after
  /// max_rounds or when no scale moved by more than `tolerance` (relative). Returns the rounds.
  std::vector<CovarianceCalibrationRound> CalibrateCovarianceScales(
      const std::vector<FactorType>& types, int max_rounds, double tolerance = 0.02,
      double min_redundancy = 6.0, double min_fraction = 0.25);

  int NumKeyFrames() const { return static_cast<int>(states_.size()); }
  int NumFactors() const { return static_cast<int>(factors_.size()); }
  NavState State(int k) const;
  SE3 Pose(int k) const;
  std::vector<NavState> States() const;
  const KeyFrameGraphConfig& config() const { return config_; }
  /// Reports of every optimization so far.
  const std::vector<SolveReport>& reports() const { return reports_; }

 private:
  struct StateBlocks {
    int64_t t_ns = 0;
    double pose[7];
    double speed_bias[9];
    double gnss_error[3] = {0.0, 0.0, 0.0};
    double lidar_jitter[6] = {0.0, 0.0, 0.0, 0.0, 0.0, 0.0};
  };
  struct Factor {
    FactorType type;
    std::vector<int> keyframes;
    std::vector<double*> blocks;
    std::unique_ptr<ceres::CostFunction> cost;
    std::unique_ptr<ceres::LossFunction> loss;
    std::vector<bool> is_speed_bias;  // per block
    /// Per block: the size of a plain vector block (GNSS error 3, lidar jitter 6), 0 otherwise.
    std::vector<int> vector_size;
    /// Pre-integrated factors (IMU, wheel): re-integrates at the current bias (and scale) when
    /// it moved too far from the linearization point; true when it did.
    Relinearize relinearize;
    bool needs_imu = false;  // the speed-bias prior: only meaningful with the IMU on
    bool in_problem = false;
    ceres::ResidualBlockId residual_id = nullptr;  // once in_problem
  };

  void CheckIndex(int k, const char* what) const;
  enum class Block { kPose, kSpeedBias, kScale, kGnssError, kLidarJitter };
  struct BlockRef {
    int keyframe;
    Block kind;
  };
  Factor& AddFactor(FactorType type, const std::vector<BlockRef>& blocks,
                    std::unique_ptr<ceres::CostFunction> cost,
                    std::unique_ptr<ceres::LossFunction> loss = nullptr);
  std::string FactorName(const Factor& f) const;
  /// `cost` behind the covariance scale of `type` (ScaledCovarianceCost).
  std::unique_ptr<ceres::CostFunction> WithCovarianceScale(
      FactorType type, std::unique_ptr<ceres::CostFunction> cost);
  /// tr(J_g H^-1 J_g^T) for each group g of `factors` (group[i] names factors[i]'s group; ""
  /// for none) over every variable block of the problem, with or without the robust losses'
  /// weights; *parameters is the tangent dimension of those blocks.
  /// A group named with a trailing '#' is split by row: row n of each of its factors goes to
  /// the group named with n appended ("in#" -> "in#0", "in#1", ...).
  /// `weighted` (optional, one entry per factor): further groups of combinations of that
  /// factor's rows, (group name, B), each column of B one combination (tr(B^T A B), A the
  /// factor's block of the hat matrix).
  using WeightedRows = std::vector<std::pair<std::string, Eigen::MatrixXd>>;
  std::map<std::string, double> AbsorbedDimensions(
      const std::vector<const Factor*>& factors, const std::vector<std::string>& group,
      bool apply_loss, int* parameters, const std::vector<WeightedRows>* weighted = nullptr);
  struct CalibrationStep {
    double chi2 = 0.0;
    int dof = 0;
    double redundancy = 0.0;
    int outliers = 0;
  };
  /// With `axes`, the lidar odometry factors' rows are also summed per axis (row i of each
  /// whitened residual) into (*axes)[i]; the whole step is then their sum.
  /// With `parts`, the wheel factors' chi^2 and redundancy are also split by encoder density
  /// (wheel_noise_split.h) into (*parts)[i], kWheelNoiseParts' order.
  CalibrationStep StepFor(const std::vector<FactorType>& types,
                          std::array<CalibrationStep, 6>* axes = nullptr,
                          std::array<CalibrationStep, 3>* parts = nullptr);
  void AddWheelParts(const Factor& f, std::array<CalibrationStep, 3>* parts,
                     WeightedRows* weighted) const;
  void CheckFinite(const Factor& f) const;
  /// AddGnss / AddGnssWithError: the fix, with or without the error block.
  int AddGnssFix(int k, const Eigen::Vector3d& p_n, const Eigen::Matrix3d& cov, bool with_error);

  /// The key frames a solve may move (k0 on) and the older blocks it holds.
  struct Window {
    int k0 = 0;
    size_t first = 0;           ///< factors_[first, end) may reach into the window
    std::vector<double*> held;  ///< blocks before k0 in factors that reach into the window
    std::unordered_set<const double*> held_set;
    bool Reaches(const Factor& f) const;
    bool Active(const Factor& f) const;  ///< in the problem and in this solve
  };
  Window SelectWindow(SolveKind kind, int window_keyframes);
  void OfferNewFactors();
  void UpdateGauge(const Window& w, SolveReport& report);
  void RelinearizeWindow(const Window& w, SolveReport& report);
  void SolveWithCeres(const Window& w, SolveReport& report);
  void SolveWithSparseLm(SolveKind kind, const Window& w, SolveReport& report);
  void SolveOnce(SolveKind kind, const Window& w, SolveReport& report);
  void SolveWithLoopGnc(SolveKind kind, const Window& w, SolveReport& report);

  KeyFrameGraphConfig config_;
  std::deque<StateBlocks> states_;  // deque: block addresses stay valid as key frames are added
  std::vector<Factor> factors_;
  // reach_[i]: the newest key frame of factors_[0..i] (non-decreasing). A window starting at key
  // frame k0 touches no factor before the first i with reach_[i] >= k0, so a window solve walks
  // only the factors from there: O(window) instead of O(graph) on a drive whose factors arrive
  // with their newest key frame.
  std::vector<int> reach_;
  size_t factors_offered_ = 0;  // factors_[0, this) were offered to the problem already
  PoseManifold manifold_;
  std::unique_ptr<ceres::Problem> problem_;
  double wheel_scale_ = 1.0;
  std::array<double, kNumFactorTypes> covariance_scales_{1.0, 1.0, 1.0, 1.0, 1.0,
                                                         1.0, 1.0, 1.0, 1.0};  // by FactorType
  std::array<double, 6> lidar_axis_scales_{1.0, 1.0, 1.0, 1.0, 1.0, 1.0};
  std::array<double, 3> wheel_noise_scales_{1.0, 1.0, 1.0};
  int keyframes_at_last_solve_ = 0;
  bool gauge_held_ = false;
  std::vector<SolveReport> reports_;
};

}  // namespace fusemap
