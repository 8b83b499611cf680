#include "fusemap/eval/pose_error.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdio>

#include "fusemap/core/error.h"
#include "fusemap/eval/alignment.h"

namespace fusemap::eval {
namespace {

std::string Num(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%g", v);
  return buf;
}

}  // namespace

const char* PoseRelationName(PoseRelation relation) {
  switch (relation) {
    case PoseRelation::kTranslation:
      return "trans";
    case PoseRelation::kRotationDeg:
      return "rot";
    case PoseRelation::kFull:
      return "full";
  }
  return "?";
}

const char* PoseRelationUnit(PoseRelation relation) {
  switch (relation) {
    case PoseRelation::kTranslation:
      return "m";
    case PoseRelation::kRotationDeg:
      return "deg";
    case PoseRelation::kFull:
      return "";
  }
  return "";
}

PoseRelation PoseRelationFromName(const std::string& name, const std::string& field) {
  if (name == "trans") return PoseRelation::kTranslation;
  if (name == "rot") return PoseRelation::kRotationDeg;
  if (name == "full") return PoseRelation::kFull;
  throw ConfigError(field, "unknown pose relation '" + name + "' (expected trans, rot or full)");
}

const char* DeltaUnitName(DeltaUnit unit) { return unit == DeltaUnit::kFrames ? "frames" : "m"; }

DeltaUnit DeltaUnitFromName(const std::string& name, const std::string& field) {
  if (name == "frames" || name == "f") return DeltaUnit::kFrames;
  if (name == "m") return DeltaUnit::kMeters;
  throw ConfigError(field, "unknown delta unit '" + name + "' (expected frames or m)");
}

ErrorStats ComputeStats(const std::vector<double>& errors) {
  if (errors.empty()) throw NumericError("error statistics of an empty error array");
  ErrorStats s;
  s.count = errors.size();
  const double n = static_cast<double>(errors.size());
  double sum = 0.0;
  s.min = errors.front();
  s.max = errors.front();
  for (double e : errors) {
    if (!std::isfinite(e)) throw NumericError("error array holds a non-finite value");
    sum += e;
    s.sse += e * e;
    s.min = std::min(s.min, e);
    s.max = std::max(s.max, e);
  }
  s.mean = sum / n;
  s.rmse = std::sqrt(s.sse / n);
  double var = 0.0;
  for (double e : errors) var += (e - s.mean) * (e - s.mean);
  s.std = std::sqrt(var / n);
  std::vector<double> sorted = errors;
  const size_t mid = sorted.size() / 2;
  std::nth_element(sorted.begin(), sorted.begin() + static_cast<std::ptrdiff_t>(mid), sorted.end());
  s.median = sorted[mid];
  if (sorted.size() % 2 == 0) {
    const double lower =
        *std::max_element(sorted.begin(), sorted.begin() + static_cast<std::ptrdiff_t>(mid));
    s.median = 0.5 * (lower + s.median);
  }
  return s;
}

double RelationError(const Eigen::Matrix4d& E, PoseRelation relation) {
  switch (relation) {
    case PoseRelation::kTranslation:
      return E.topRightCorner<3, 1>().norm();
    case PoseRelation::kRotationDeg: {
      // The angle of the rotation vector, through a unit quaternion (as scipy's as_rotvec).
      const Eigen::Quaterniond q =
          Eigen::Quaterniond(Eigen::Matrix3d(E.topLeftCorner<3, 3>())).normalized();
      const double angle = 2.0 * std::atan2(q.vec().norm(), std::abs(q.w()));
      return angle * 180.0 / M_PI;
    }
    case PoseRelation::kFull:
      return (E - Eigen::Matrix4d::Identity()).norm();
  }
  return 0.0;
}

ErrorSeries ComputeApe(const Trajectory& ref, const Trajectory& est, PoseRelation relation) {
  if (ref.size() != est.size()) {
    throw NumericError("APE needs associated trajectories of equal size (" +
                       std::to_string(ref.size()) + " vs " + std::to_string(est.size()) + ")");
  }
  ErrorSeries out;
  out.relation = relation;
  out.errors.reserve(est.size());
  for (size_t i = 0; i < est.size(); ++i) {
    if (relation == PoseRelation::kTranslation) {
      out.errors.push_back((est.Position(i) - ref.Position(i)).norm());
    } else {
      out.errors.push_back(RelationError(InverseRigid(ref.T_w_b[i]) * est.T_w_b[i], relation));
    }
    out.index.push_back(i);
  }
  out.stats = ComputeStats(out.errors);
  return out;
}

std::vector<std::pair<size_t, size_t>> RpePairs(const Trajectory& traj, const RpeOptions& options) {
  if (!std::isfinite(options.delta) || options.delta <= 0.0) {
    throw ConfigError("rpe_delta", "must be positive, got " + Num(options.delta));
  }
  std::vector<size_t> ids;
  if (options.unit == DeltaUnit::kFrames) {
    if (options.delta != std::floor(options.delta)) {
      throw ConfigError("rpe_delta", "must be a whole number of frames, got " + Num(options.delta));
    }
    // A step at or beyond the trajectory's length gives no pair; beyond 2^64 the conversion
    // below would be undefined (it once gave a step of 0 and a loop without end).
    if (options.delta < static_cast<double>(traj.size())) {
      const auto step = static_cast<size_t>(options.delta);
      for (size_t i = 0; i < traj.size(); i += step) ids.push_back(i);
    }
  } else {
    double path = 0.0;
    for (size_t i = 0; i < traj.size(); ++i) {
      if (i > 0) path += (traj.Position(i) - traj.Position(i - 1)).norm();
      if (path >= options.delta) {
        ids.push_back(i);
        path = 0.0;
      }
    }
  }
  std::vector<std::pair<size_t, size_t>> pairs;
  for (size_t k = 1; k < ids.size(); ++k) pairs.emplace_back(ids[k - 1], ids[k]);
  if (pairs.empty()) {
    throw NumericError("RPE: delta = " + Num(options.delta) + " " + DeltaUnitName(options.unit) +
                       " gives no pose pair among " + std::to_string(traj.size()) +
                       " poses; use a smaller delta");
  }
  return pairs;
}

ErrorSeries ComputeRpe(const Trajectory& ref, const Trajectory& est, PoseRelation relation,
                       const RpeOptions& options) {
  if (ref.size() != est.size()) {
    throw NumericError("RPE needs associated trajectories of equal size (" +
                       std::to_string(ref.size()) + " vs " + std::to_string(est.size()) + ")");
  }
  ErrorSeries out;
  out.relation = relation;
  out.pairs = RpePairs(options.pairs_from_reference ? ref : est, options);
  for (const auto& [i, j] : out.pairs) {
    const Eigen::Matrix4d ref_ij = InverseRigid(ref.T_w_b[i]) * ref.T_w_b[j];
    const Eigen::Matrix4d est_ij = InverseRigid(est.T_w_b[i]) * est.T_w_b[j];
    out.errors.push_back(RelationError(InverseRigid(ref_ij) * est_ij, relation));
    out.index.push_back(j);
  }
  out.stats = ComputeStats(out.errors);
  return out;
}

}  // namespace fusemap::eval
