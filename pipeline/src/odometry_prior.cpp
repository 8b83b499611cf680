#include "odometry_prior.h"

#include <Eigen/Cholesky>
#include <cmath>
#include <cstdio>
#include <cstdlib>

#include "fusemap/core/conventions.h"
#include "fusemap/core/error.h"
#include "fusemap/core/so3.h"
#include "fusemap/io/trajectory_io.h"
#include "graph_session.h"

namespace fusemap::pipeline {
namespace {

constexpr int64_t kStampToleranceNs = 1000000;  // 1 ms

Trajectory ReadPoseFile(const std::string& path, TrajectoryFormat* format) {
  *format = DetectTrajectoryFormat(path);
  return ReadTrajectory(path, *format);
}

void CheckCount(const std::string& path, size_t poses, size_t scans, const std::string& what) {
  if (poses != scans) {
    throw InputError(path, 0,
                     "has " + std::to_string(poses) + " poses for " + std::to_string(scans) +
                         " scans; " + what + " needs one pose per scan");
  }
}

SE3 PoseOf(const Trajectory& tr, size_t i) {
  const Eigen::Matrix4d& T = tr.T_w_b[i];
  const Eigen::Quaterniond q(Eigen::Matrix3d(T.topLeftCorner<3, 3>()));
  return SE3(q.normalized(), T.topRightCorner<3, 1>());
}

}  // namespace

std::optional<Vector6d> LidarPriorSpread::Add(const SE3& lidar_step, const SE3& prior_step) {
  const Vector6d d = LogDecoupled(prior_step.Inverse() * lidar_step);
  if (!d.allFinite()) return std::nullopt;
  sum_ += d * d.transpose();
  sum_d_ += d;
  ++count_;
  return d;
}

Vector6d LidarPriorSpread::Mean() const {
  return count_ > 0 ? Vector6d(sum_d_ / count_) : Vector6d(Vector6d::Zero());
}

SE3 LidarPriorSpread::Correct(const SE3& prior_step, const Vector6d& d) const {
  const Vector6d c = d - Mean();
  return prior_step * SE3(so3::ExpQ(c.tail<3>()), c.head<3>());
}

Matrix6d LidarPriorSpread::Spread() const {
  // Not centred on the mean: the mean taken out is itself an estimate, and varies along a drive.
  return count_ > 0 ? Matrix6d(sum_ / count_) : Matrix6d(Matrix6d::Zero());
}

std::optional<Matrix6d> LidarPriorSpread::Widen(const Matrix6d& information, double scale,
                                                const Vector6d& d) const {
  if (!(scale > 0.0) || !std::isfinite(scale)) {
    throw Error("LidarPriorSpread: covariance scale must be finite and > 0, got " +
                std::to_string(scale));
  }
  if (count_ == 0) return information;
  const Matrix6d sym = 0.5 * (information + information.transpose());
  if (!sym.allFinite()) return std::nullopt;
  const Eigen::LLT<Matrix6d> llt(sym);
  if (llt.info() != Eigen::Success) return std::nullopt;
  // The step's own disagreement about the mean as well: one that strays far from the prior
  // counts less than the drive's typical step (a robust weight without a tuned kernel).
  const Vector6d own = d - Mean();
  const Matrix6d cov = scale * llt.solve(Matrix6d::Identity()) + Spread() + own * own.transpose();
  const Eigen::LLT<Matrix6d> wide(0.5 * (cov + cov.transpose()));
  if (wide.info() != Eigen::Success) return std::nullopt;
  const Matrix6d out = scale * wide.solve(Matrix6d::Identity());
  if (!out.allFinite()) return std::nullopt;
  return Matrix6d(0.5 * (out + out.transpose()));
}

ExternalPoses ReadOdometryPrior(const std::string& path, const SensorLog& log) {
  TrajectoryFormat format;
  const Trajectory tr = ReadPoseFile(path, &format);
  CheckCount(path, tr.size(), log.scans.size(), "--odometry");
  ExternalPoses out;
  out.path = path;
  out.format = TrajectoryFormatName(format);
  out.T_w_l.reserve(tr.size());
  for (size_t i = 0; i < tr.size(); ++i) {
    if (tr.stamped() && std::llabs(tr.t_ns[i] - log.scans[i].t_ns) > kStampToleranceNs) {
      // Pose lines are the file's non-blank, non-comment lines; name the pose by its index.
      throw InputError(path, 0,
                       "pose " + std::to_string(i + 1) + " is stamped " +
                           std::to_string(NsToSec(tr.t_ns[i])) + " s but scan " +
                           std::to_string(i) + " (" + log.scans[i].path + ") at " +
                           std::to_string(NsToSec(log.scans[i].t_ns)) +
                           " s; a TUM odometry file stamps each scan's pose at the scan's time");
    }
    out.T_w_l.push_back(PoseOf(tr, i));
  }
  return out;
}

std::vector<StampedPose> ReadReferencePoses(const std::string& path, const SensorLog& log,
                                            const SE3& T_b_l, std::string* format_name) {
  TrajectoryFormat format;
  const Trajectory tr = ReadPoseFile(path, &format);
  if (format_name) *format_name = TrajectoryFormatName(format);
  if (!tr.stamped()) CheckCount(path, tr.size(), log.scans.size(), "a --reference without stamps");
  const SE3 T_l_b = T_b_l.Inverse();
  std::vector<StampedPose> out(tr.size());
  for (size_t i = 0; i < tr.size(); ++i) {
    const SE3 T_w_b = PoseOf(tr, i) * T_l_b;
    out[i] = {tr.stamped() ? tr.t_ns[i] : log.scans[i].t_ns, T_w_b.q, T_w_b.p};
  }
  return out;
}

void AddInputNotes(const PipelineConfig& config, DatasetKind kind, const ExternalPoses* prior,
                   const std::string& reference_path, const std::string& reference_format,
                   bool log_has_ground_truth, std::vector<std::string>* notes) {
  if (kind == DatasetKind::kScanFolder && config.odometry.deskew) {
    notes->push_back(
        "scans not deskewed: a scan folder's scans are taken as already motion-compensated");
  }
  if (prior) {
    char text[512];
    std::snprintf(text, sizeof(text),
                  "odometry prior from %s (%s, %zu poses): each scan's prediction%s",
                  prior->path.c_str(), prior->format.c_str(), prior->T_w_l.size(),
                  config.factors.odometry ? "" : "; odometry factors off (factors.odometry)");
    std::string note = text;
    if (config.factors.odometry) {
      std::snprintf(text, sizeof(text),
                    ", and an odometry factor between consecutive key frames (sigma %g m, %g deg)",
                    config.odometry_prior.sigma_translation_m,
                    config.odometry_prior.sigma_rotation_deg);
      note += text;
    }
    notes->push_back(note);
  }
  if (!reference_path.empty()) {
    notes->push_back("evaluated against " + reference_path + " (" + reference_format +
                     "): a reference, not ground truth" +
                     (log_has_ground_truth ? "; the log's own ground truth is not evaluated" : ""));
  }
}

void GraphSession::AddOdometryPrior(int k, const KeyFrameInput& kf) {
  if (!kf.prior_T_w_l || !last_prior_T_w_l_) return;
  const OdometryPriorConfig& c = ctx_.config->odometry_prior;
  const double sr = c.sigma_rotation_deg * M_PI / 180.0;
  Matrix6d cov_l = Matrix6d::Zero();
  cov_l.diagonal() << Eigen::Vector3d::Constant(c.sigma_translation_m * c.sigma_translation_m),
      Eigen::Vector3d::Constant(sr * sr);
  const SE3 T_li_lj = last_prior_T_w_l_->Inverse() * *kf.prior_T_w_l;
  const RelativePoseMeasurement m = RelativePoseMeasurement::FromLidar(T_li_lj, cov_l, ctx_.T_b_l);
  graph_.AddOdometry(k - 1, k, m);
  // g2o's information is over [dp, vec(dq)] (dtheta = 2 vec(dq)).
  Matrix6d J = Matrix6d::Identity();
  J.bottomRightCorner<3, 3>() *= 2.0;
  g2o_.edges.push_back({k - 1, k, m.T_i_j, J.transpose() * m.covariance.inverse() * J, 0});
  ++odometry_factors_;
}

}  // namespace fusemap::pipeline
