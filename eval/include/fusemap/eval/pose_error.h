// Absolute and relative pose errors with evo's definitions, and their statistics.
#pragma once

#include <cstddef>
#include <string>
#include <utility>
#include <vector>

#include "fusemap/core/trajectory.h"

namespace fusemap::eval {

/// What of the error pose E is measured.
enum class PoseRelation {
  kTranslation,  ///< |translation of E| [m] (APE: |p_est - p_ref|, as evo computes it)
  kRotationDeg,  ///< rotation angle of E [deg]
  kFull,         ///< ||E - I_4||_F, dimensionless
};
const char* PoseRelationName(PoseRelation relation);  ///< "trans" / "rot" / "full"
const char* PoseRelationUnit(PoseRelation relation);  ///< "m" / "deg" / ""
/// "trans" / "rot" / "full"; ConfigError(field, ...) on anything else.
PoseRelation PoseRelationFromName(const std::string& name, const std::string& field);

/// evo's statistics of an error array: std is the population one (numpy's ddof = 0), the
/// median of an even count the mean of the two middle values.
struct ErrorStats {
  size_t count = 0;
  double rmse = 0.0, mean = 0.0, median = 0.0, std = 0.0, min = 0.0, max = 0.0, sse = 0.0;
};
/// Throws NumericError on an empty array or a non-finite value.
ErrorStats ComputeStats(const std::vector<double>& errors);

/// One error per pose (APE) or per pose pair (RPE), in trajectory order, with where it belongs.
struct ErrorSeries {
  PoseRelation relation = PoseRelation::kTranslation;
  std::vector<double> errors;
  std::vector<size_t> index;                     ///< the (second) pose of each error
  std::vector<std::pair<size_t, size_t>> pairs;  ///< RPE only: (i, j) of each error
  ErrorStats stats;
};

/// APE of associated, aligned trajectories (pose i with pose i): E_i = ref_i^-1 est_i.
ErrorSeries ComputeApe(const Trajectory& ref, const Trajectory& est, PoseRelation relation);

enum class DeltaUnit { kFrames, kMeters };
const char* DeltaUnitName(DeltaUnit unit);  ///< "frames" / "m"
DeltaUnit DeltaUnitFromName(const std::string& name, const std::string& field);

struct RpeOptions {
  double delta = 1.0;
  DeltaUnit unit = DeltaUnit::kFrames;
  /// evo's --pairs_from_reference: the path-length pairs come from the reference instead of the
  /// (aligned) estimate. Only matters for kMeters.
  bool pairs_from_reference = false;
};

/// evo's consecutive (not all-pairs) index pairs: frames -> (0, d), (d, 2d), ...; metres -> the
/// indices where the path travelled since the last chosen index (or since pose 0) reaches delta,
/// paired consecutively. Throws ConfigError on a bad delta and NumericError when no pair exists.
std::vector<std::pair<size_t, size_t>> RpePairs(const Trajectory& traj, const RpeOptions& options);

/// RPE: E = (ref_i^-1 ref_j)^-1 (est_i^-1 est_j) over RpePairs; index holds j.
ErrorSeries ComputeRpe(const Trajectory& ref, const Trajectory& est, PoseRelation relation,
                       const RpeOptions& options);

/// The relation's value of an error pose E.
double RelationError(const Eigen::Matrix4d& E, PoseRelation relation);

}  // namespace fusemap::eval
