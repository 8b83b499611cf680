// The ablation: the key frames of the one front end replayed into one more back end per factor
// subset (AblationVariants), each trajectory written and scored.
#pragma once

#include <filesystem>
#include <vector>

#include "fusemap/core/types.h"
#include "fusemap/pipeline/run.h"
#include "graph_session.h"

namespace fusemap::pipeline {

/// One row per AblationVariants() entry: a row whose factors are those of `main` takes its
/// trajectory and figures; every other row runs a GraphSession of its own over `keyframes`.
/// Writes ablation/<slug>.tum and, when scored against `truth`, ablation/<slug>_errors.csv.
std::vector<AblationRow> RunAblation(const SessionContext& ctx, const GraphSession& main,
                                     const std::vector<StampedPose>& main_trajectory,
                                     const std::vector<KeyFrameInput>& keyframes,
                                     const std::vector<StampedPose>& truth,
                                     const std::filesystem::path& partial);

}  // namespace fusemap::pipeline
