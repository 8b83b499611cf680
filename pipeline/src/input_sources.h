// What a run takes from where: the source of each factor type's measurements and the inputs
// derived from the log's reference (its ground truth), for report.json, the console and
// report.html (RunResult::factor_sources, RunResult::reference_derived).
#pragma once

#include <string>

#include "fusemap/frontend/odometry.h"
#include "fusemap/pipeline/run.h"
#include "graph_session.h"

namespace fusemap::pipeline {

/// Where the run's start pose came from (run_setup.h StartPose, or the motion stage's).
struct StartPoseSource {
  std::string source;
  bool from_reference = false;
};

/// Fills result->reference_inputs, factor_sources and reference_derived from the sessions'
/// context (its log's stream sources, the GNSS source), the main session's factors and start
/// velocity, the start pose and the lidar odometry's options (null without a lidar front end).
void NameInputSources(const SessionContext& ctx, const GraphSession& main,
                      const StartPoseSource& start, const frontend::OdometryOptions* lidar,
                      RunResult* result);

}  // namespace fusemap::pipeline
