// One evaluation of an estimate against a reference, in evo's order: associate, align, then
// APE, RPE and KITTI's segment metric on the aligned estimate. Everything comes back as values
// (stats, per-pose errors, stamps, the aligned trajectory) for printing, JSON and the report.
#pragma once

#include "fusemap/core/trajectory.h"
#include "fusemap/eval/alignment.h"
#include "fusemap/eval/association.h"
#include "fusemap/eval/kitti_metric.h"
#include "fusemap/eval/pose_error.h"

namespace fusemap::eval {

struct EvalOptions {
  AlignMode align = AlignMode::kSE3;
  PoseRelation relation = PoseRelation::kTranslation;  ///< for APE and RPE alike
  RpeOptions rpe;
  double max_diff_s = 0.01;   ///< association window [s] (evo's --t_max_diff)
  double est_offset_s = 0.0;  ///< added to the estimate's stamps [s] (evo's --t_offset)
  bool kitti_metric = true;
};

struct EvalResult {
  EvalOptions options;
  size_t ref_poses = 0;  ///< before association
  size_t est_poses = 0;
  Association association;
  Trajectory ref;          ///< associated reference poses
  Trajectory est_aligned;  ///< associated estimate after the alignment
  Sim3Transform alignment;
  ErrorSeries ape;
  ErrorSeries rpe;
  KittiMetric kitti;
};

/// Throws InputError (no associated poses, mismatched formats, too few poses for the
/// alignment), ConfigError (bad options) or NumericError (no RPE pair for the delta).
EvalResult Evaluate(const Trajectory& ref, const Trajectory& est, const EvalOptions& options);

}  // namespace fusemap::eval
