#include "fusemap/backend/keyframe_graph.h"

#include <ceres/covariance.h>
#include <ceres/solver.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <unordered_map>
#include <unordered_set>

#include "fusemap/backend/sparse_lm.h"
#include "fusemap/core/error.h"
#include "fusemap/factors/gnss_bias_factor.h"
#include "fusemap/factors/gnss_factor.h"
#include "fusemap/factors/lidar_jitter_factor.h"
#include "fusemap/factors/odometer_factor.h"
#include "pose_graph_gnc.h"
#include "scaled_covariance_cost.h"

namespace fusemap {

const char* FactorTypeName(FactorType type) {
  switch (type) {
    case FactorType::kPrior:
      return "prior";
    case FactorType::kLidar:
      return "lidar";
    case FactorType::kGnss:
      return "gnss";
    case FactorType::kImu:
      return "imu";
    case FactorType::kLoop:
      return "loop";
    case FactorType::kWheel:
      return "wheel";
    case FactorType::kOdometry:
      return "odometry";
    case FactorType::kGnssError:
      return "gnss_error";
    case FactorType::kLidarJitter:
      return "lidar_jitter";
  }
  return "unknown";
}

SolverSettings KeyFrameGraphSolverSettings() {
  SolverSettings s;
  s.sparse_library = "auto";
  return s;
}

bool FactorSwitches::Enabled(FactorType type) const {
  switch (type) {
    case FactorType::kPrior:
      return prior;
    case FactorType::kLidar:
    case FactorType::kLidarJitter:
      return lidar;
    case FactorType::kGnss:
    case FactorType::kGnssError:
      return gnss;
    case FactorType::kImu:
      return imu;
    case FactorType::kLoop:
      return loop;
    case FactorType::kWheel:
      return wheel;
    case FactorType::kOdometry:
      return odometry;
  }
  return false;
}

namespace {
std::unique_ptr<ceres::LossFunction> MakeLoss(RobustLoss kind, double scale) {
  switch (kind) {
    case RobustLoss::kNone:
      return nullptr;
    case RobustLoss::kHuber:
      return std::make_unique<ceres::HuberLoss>(scale);
    case RobustLoss::kCauchy:
      return std::make_unique<ceres::CauchyLoss>(scale);
    case RobustLoss::kGnc:
      return std::make_unique<gnc::WeightLoss>();
  }
  return nullptr;
}
}  // namespace

void KeyFrameGraphConfig::Validate() const {
  if (optimize_every < 1) {
    throw ConfigError("backend.optimize_every",
                      "must be >= 1, got " + std::to_string(optimize_every));
  }
  if (!(loop_loss_scale > 0.0) || !std::isfinite(loop_loss_scale)) {
    throw ConfigError("backend.loop_loss_scale",
                      "must be finite and > 0, got " + std::to_string(loop_loss_scale));
  }
  if (gnss_loss == RobustLoss::kGnc)
    throw ConfigError("backend.gnss_loss", "GNC is available for loop factors only");
  if (!(gnss_loss_scale > 0.0) || !std::isfinite(gnss_loss_scale)) {
    throw ConfigError("gnss.loss_scale",
                      "must be finite and > 0, got " + std::to_string(gnss_loss_scale));
  }
  if (wheel_loss != RobustLoss::kNone && wheel_loss != RobustLoss::kHuber)
    throw ConfigError("noise.wheel_loss", "Huber or none");
  if (!(wheel_loss_scale > 0.0) || !std::isfinite(wheel_loss_scale)) {
    throw ConfigError("noise.wheel_loss_scale",
                      "must be finite and > 0, got " + std::to_string(wheel_loss_scale));
  }
  if (!p_b_a.allFinite()) throw ConfigError("extrinsics.p_b_a", "must be finite");
  if (!T_b_l.p.allFinite() || !T_b_l.q.coeffs().allFinite())
    throw ConfigError("extrinsics.T_b_l", "must be finite");
  solver.Validate("backend.solver");
}

KeyFrameGraph::KeyFrameGraph(KeyFrameGraphConfig config) : config_(std::move(config)) {
  config_.Validate();
  ceres::Problem::Options options;
  options.cost_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  options.loss_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  options.manifold_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  problem_ = std::make_unique<ceres::Problem>(options);
}

KeyFrameGraph::~KeyFrameGraph() = default;

int KeyFrameGraph::AddKeyFrame(const NavState& s) {
  if (!states_.empty() && s.t_ns <= states_.back().t_ns) {
    throw Error("KeyFrameGraph: key-frame stamp " + std::to_string(s.t_ns) +
                " ns is not after the previous " + std::to_string(states_.back().t_ns) + " ns");
  }
  if (!s.p.allFinite() || !s.q.coeffs().allFinite() || !s.v.allFinite() || !s.ba.allFinite() ||
      !s.bg.allFinite()) {
    throw NumericError("KeyFrameGraph: initial state of key frame " +
                       std::to_string(states_.size()) + " is not finite");
  }
  StateBlocks& b = states_.emplace_back();
  b.t_ns = s.t_ns;
  PoseToArray(SE3(s.q, s.p), b.pose);
  SpeedBiasToArray(s, b.speed_bias);
  return static_cast<int>(states_.size()) - 1;
}

void KeyFrameGraph::CheckIndex(int k, const char* what) const {
  if (k < 0 || k >= NumKeyFrames()) {
    throw Error(std::string("KeyFrameGraph: ") + what + " refers to key frame " +
                std::to_string(k) + " of " + std::to_string(NumKeyFrames()));
  }
}

KeyFrameGraph::Factor& KeyFrameGraph::AddFactor(FactorType type,
                                                const std::vector<BlockRef>& blocks,
                                                std::unique_ptr<ceres::CostFunction> cost,
                                                std::unique_ptr<ceres::LossFunction> loss) {
  const std::vector<int32_t>& sizes = cost->parameter_block_sizes();
  if (sizes.size() != blocks.size()) {
    throw Error(std::string("KeyFrameGraph: ") + FactorTypeName(type) + " factor has " +
                std::to_string(sizes.size()) + " parameter blocks, expected " +
                std::to_string(blocks.size()));
  }
  Factor f;
  f.type = type;
  for (size_t n = 0; n < blocks.size(); ++n) {
    const BlockRef& b = blocks[n];
    CheckIndex(b.keyframe, FactorTypeName(type));
    const int expected = b.kind == Block::kPose          ? 7
                         : b.kind == Block::kSpeedBias   ? 9
                         : b.kind == Block::kGnssError   ? 3
                         : b.kind == Block::kLidarJitter ? 6
                                                         : 1;
    if (sizes[n] != expected) {
      throw Error(std::string("KeyFrameGraph: ") + FactorTypeName(type) + " factor block " +
                  std::to_string(n) + " has size " + std::to_string(sizes[n]) + ", expected " +
                  std::to_string(expected));
    }
    StateBlocks& s = states_[b.keyframe];
    f.blocks.push_back(b.kind == Block::kPose          ? s.pose
                       : b.kind == Block::kSpeedBias   ? s.speed_bias
                       : b.kind == Block::kGnssError   ? s.gnss_error
                       : b.kind == Block::kLidarJitter ? s.lidar_jitter
                                                       : &wheel_scale_);
    f.is_speed_bias.push_back(b.kind == Block::kSpeedBias);
    f.vector_size.push_back(b.kind == Block::kGnssError     ? 3
                            : b.kind == Block::kLidarJitter ? 6
                                                            : 0);
    if (b.kind != Block::kScale && (f.keyframes.empty() || f.keyframes.back() != b.keyframe)) {
      f.keyframes.push_back(b.keyframe);
    }
  }
  f.cost = std::move(cost);
  f.loss = std::move(loss);
  const int newest =
      f.keyframes.empty() ? 0 : *std::max_element(f.keyframes.begin(), f.keyframes.end());
  reach_.push_back(reach_.empty() ? newest : std::max(reach_.back(), newest));
  factors_.push_back(std::move(f));
  return factors_.back();
}

int KeyFrameGraph::AddPrior(int k, const NavState& prior, const Matrix6d& pose_covariance,
                            const Matrix9d& speed_bias_covariance) {
  CheckIndex(k, "prior");
  auto pose_prior = std::make_unique<PosePriorFactor>(SE3(prior.q, prior.p), pose_covariance);
  Vector9d sb;
  SpeedBiasToArray(prior, sb.data());
  auto sb_prior = std::make_unique<SpeedBiasPriorFactor>(sb, speed_bias_covariance);
  AddFactor(FactorType::kPrior, {{k, Block::kPose}}, std::move(pose_prior));
  const int index = NumFactors() - 1;
  AddFactor(FactorType::kPrior, {{k, Block::kSpeedBias}}, std::move(sb_prior)).needs_imu = true;
  return index;
}

int KeyFrameGraph::AddLidarOdometry(int i, int j, const SE3& T_li_lj,
                                    const Matrix6d& covariance_l) {
  const RelativePoseMeasurement m =
      RelativePoseMeasurement::FromLidar(T_li_lj, covariance_l, config_.T_b_l);
  AddFactor(FactorType::kLidar, {{i, Block::kPose}, {j, Block::kPose}},
            WithCovarianceScale(FactorType::kLidar, std::make_unique<RelativePoseFactor>(m)));
  return NumFactors() - 1;
}

int KeyFrameGraph::AddLidarOdometryWithJitter(int i, int j, const SE3& T_li_lj,
                                              const Matrix6d& cov_step_l) {
  const RelativePoseMeasurement m =
      RelativePoseMeasurement::FromLidar(T_li_lj, cov_step_l, config_.T_b_l);
  AddFactor(
      FactorType::kLidar,
      {{i, Block::kPose}, {i, Block::kLidarJitter}, {j, Block::kPose}, {j, Block::kLidarJitter}},
      WithCovarianceScale(FactorType::kLidar, std::make_unique<LidarJitterStepFactor>(m)));
  return NumFactors() - 1;
}

int KeyFrameGraph::AddLidarJitterPrior(int k, const Matrix6d& cov_jitter_l) {
  // The jitter is a right perturbation of the body pose: the front end's lidar pose T_w_b T_b_l
  // perturbed by e_l is T_w_b perturbed by AdjointDecoupled(T_b_l) e_l (as FromLidar carries the
  // steps' covariances).
  const Matrix6d Ad = AdjointDecoupled(config_.T_b_l);
  AddFactor(FactorType::kLidarJitter, {{k, Block::kLidarJitter}},
            WithCovarianceScale(FactorType::kLidarJitter, std::make_unique<LidarJitterPriorFactor>(
                                                              Ad * cov_jitter_l * Ad.transpose())));
  return NumFactors() - 1;
}

int KeyFrameGraph::AddGnssFix(int k, const Eigen::Vector3d& p_n, const Eigen::Matrix3d& cov,
                              bool with_error) {
  if (!p_n.allFinite()) {
    throw NumericError("KeyFrameGraph: GNSS position at key frame " + std::to_string(k) +
                       " is not finite");
  }
  std::vector<BlockRef> blocks = {{k, Block::kPose}};
  if (with_error) blocks.push_back({k, Block::kGnssError});
  const auto state =
      with_error ? GnssPositionFactor::ErrorState::kInState : GnssPositionFactor::ErrorState::kNone;
  AddFactor(FactorType::kGnss, blocks,
            WithCovarianceScale(FactorType::kGnss, std::make_unique<GnssPositionFactor>(
                                                       p_n, cov, config_.p_b_a, state)),
            MakeLoss(config_.gnss_loss, config_.gnss_loss_scale));
  return NumFactors() - 1;
}

int KeyFrameGraph::AddGnss(int k, const Eigen::Vector3d& p_n, const Eigen::Matrix3d& cov_enu) {
  return AddGnssFix(k, p_n, cov_enu, /*with_error=*/false);
}

int KeyFrameGraph::AddGnssWithError(int k, const Eigen::Vector3d& p_n,
                                    const Eigen::Matrix3d& cov_white) {
  return AddGnssFix(k, p_n, cov_white, /*with_error=*/true);
}

int KeyFrameGraph::AddGnssErrorPrior(int k, const Eigen::Matrix3d& cov_error) {
  AddFactor(FactorType::kGnssError, {{k, Block::kGnssError}},
            WithCovarianceScale(FactorType::kGnssError,
                                std::make_unique<GnssBiasPriorFactor>(cov_error)));
  return NumFactors() - 1;
}

int KeyFrameGraph::AddGnssErrorLink(int i, int j, double dt_s, double tau_s,
                                    const Eigen::Matrix3d& cov_error) {
  AddFactor(FactorType::kGnssError, {{i, Block::kGnssError}, {j, Block::kGnssError}},
            WithCovarianceScale(FactorType::kGnssError,
                                std::make_unique<GnssBiasLinkFactor>(dt_s, tau_s, cov_error)));
  return NumFactors() - 1;
}

void KeyFrameGraph::SetGnssCorrelationTime(double tau_s) {
  for (Factor& f : factors_) {
    if (f.type != FactorType::kGnssError) continue;
    auto& scaled = static_cast<ScaledCovarianceCost&>(*f.cost);
    if (auto* link = dynamic_cast<GnssBiasLinkFactor*>(&scaled.mutable_inner())) {
      link->SetCorrelationTime(tau_s);
    }
  }
}

Eigen::Vector3d KeyFrameGraph::GnssError(int k) const {
  CheckIndex(k, "GNSS error request");
  return Eigen::Vector3d(states_[k].gnss_error);
}

int KeyFrameGraph::AddImu(int i, int j, std::shared_ptr<ImuPreintegration> preintegration) {
  auto factor = std::make_unique<ImuFactor>(std::move(preintegration));
  ImuFactor* raw = factor.get();
  AddFactor(FactorType::kImu,
            {{i, Block::kPose}, {i, Block::kSpeedBias}, {j, Block::kPose}, {j, Block::kSpeedBias}},
            WithCovarianceScale(FactorType::kImu, std::move(factor)))
      .relinearize = [raw](const double* speed_bias_i, const double*) {
    return raw->RelinearizeIfNeeded(speed_bias_i);
  };
  return NumFactors() - 1;
}

int KeyFrameGraph::AddLoopClosure(int i, int j, const RelativePoseMeasurement& measurement) {
  AddFactor(
      FactorType::kLoop, {{i, Block::kPose}, {j, Block::kPose}},
      WithCovarianceScale(FactorType::kLoop, std::make_unique<RelativePoseFactor>(measurement)),
      MakeLoss(config_.loop_loss, config_.loop_loss_scale));
  return NumFactors() - 1;
}

int KeyFrameGraph::AddOdometry(int i, int j, const RelativePoseMeasurement& measurement) {
  AddFactor(FactorType::kOdometry, {{i, Block::kPose}, {j, Block::kPose}},
            WithCovarianceScale(FactorType::kOdometry,
                                std::make_unique<RelativePoseFactor>(measurement)));
  return NumFactors() - 1;
}

int KeyFrameGraph::AddWheelFactor(int i, int j, std::unique_ptr<ceres::CostFunction> factor,
                                  Relinearize relinearize) {
  if (!factor) throw Error("KeyFrameGraph: null wheel factor");
  std::vector<BlockRef> blocks = {{i, Block::kPose}, {i, Block::kSpeedBias}, {j, Block::kPose}};
  if (factor->parameter_block_sizes().size() == 4) blocks.push_back({i, Block::kScale});
  // A factor added after the encoder's densities were calibrated gets them too.
  auto* odometer = dynamic_cast<OdometerFactor*>(factor.get());
  if (odometer != nullptr && wheel_noise_scales_ != std::array<double, 3>{1.0, 1.0, 1.0}) {
    odometer->SetEncoderNoiseScales(wheel_noise_scales_);
  }
  AddFactor(FactorType::kWheel, blocks, WithCovarianceScale(FactorType::kWheel, std::move(factor)),
            MakeLoss(config_.wheel_loss, config_.wheel_loss_scale))
      .relinearize = std::move(relinearize);
  return NumFactors() - 1;
}

bool KeyFrameGraph::OptimizationDue() const {
  return NumKeyFrames() - keyframes_at_last_solve_ >= config_.optimize_every;
}

std::string KeyFrameGraph::FactorName(const Factor& f) const {
  std::string name = std::string(FactorTypeName(f.type)) + " factor ";
  if (f.keyframes.size() == 1) return name + "at key frame " + std::to_string(f.keyframes[0]);
  return name + std::to_string(f.keyframes.front()) + " -> " + std::to_string(f.keyframes.back());
}

void KeyFrameGraph::CheckFinite(const Factor& f) const {
  std::vector<double> r(static_cast<size_t>(f.cost->num_residuals()));
  const bool ok = f.cost->Evaluate(f.blocks.data(), r.data(), nullptr);
  for (const double v : r) {
    if (!ok || !std::isfinite(v)) throw NumericError(FactorName(f) + ": residual is not finite");
  }
}

std::vector<Matrix6d> KeyFrameGraph::PoseCovariances(const std::vector<int>& keyframes) {
  ceres::Covariance::Options options;
  options.num_threads = config_.solver.num_threads;
  options.algorithm_type = ceres::SPARSE_QR;
  ceres::Covariance covariance(options);
  std::vector<std::pair<const double*, const double*>> pairs;
  for (const int k : keyframes) {
    CheckIndex(k, "covariance request");
    const double* b = states_[k].pose;
    if (!problem_->HasParameterBlock(b)) {
      throw Error("KeyFrameGraph: key frame " + std::to_string(k) +
                  " is not in the optimized problem");
    }
    pairs.emplace_back(b, b);
  }
  if (!covariance.Compute(pairs, problem_.get())) {
    throw NumericError(
        "KeyFrameGraph: marginal covariances could not be computed (rank-deficient problem)");
  }
  std::vector<Matrix6d> out;
  out.reserve(keyframes.size());
  for (const int k : keyframes) {
    Eigen::Matrix<double, 6, 6, Eigen::RowMajor> c;
    covariance.GetCovarianceBlockInTangentSpace(states_[k].pose, states_[k].pose, c.data());
    out.emplace_back(c);
  }
  return out;
}

NavState KeyFrameGraph::State(int k) const {
  CheckIndex(k, "state request");
  const StateBlocks& b = states_[k];
  NavState s;
  s.t_ns = b.t_ns;
  s.p = Eigen::Vector3d(b.pose);
  s.q = Eigen::Quaterniond(b.pose[6], b.pose[3], b.pose[4], b.pose[5]).normalized();
  s.v = Eigen::Vector3d(b.speed_bias);
  s.ba = Eigen::Vector3d(b.speed_bias + 3);
  s.bg = Eigen::Vector3d(b.speed_bias + 6);
  return s;
}

SE3 KeyFrameGraph::Pose(int k) const {
  CheckIndex(k, "pose request");
  return PoseFromArray(states_[k].pose);
}

std::vector<NavState> KeyFrameGraph::States() const {
  std::vector<NavState> out;
  out.reserve(states_.size());
  for (int k = 0; k < NumKeyFrames(); ++k) out.push_back(State(k));
  return out;
}

}  // namespace fusemap
