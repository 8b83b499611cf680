// chi^2 of a pose graph with g2o's EDGE_SE3:QUAT error. The graph type is core/pose_graph.h;
// its files are read and written by io/g2o.h.
#pragma once

#include "fusemap/core/pose_graph.h"

namespace fusemap {

/// chi^2 = sum e^T Omega e with g2o's EDGE_SE3:QUAT error (see G2oSe3Factor).
double PoseGraphChi2(const PoseGraph& graph);

}  // namespace fusemap
