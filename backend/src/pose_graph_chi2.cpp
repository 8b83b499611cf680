#include "fusemap/backend/pose_graph.h"
#include "fusemap/factors/g2o_se3_factor.h"

namespace fusemap {

double PoseGraphChi2(const PoseGraph& graph) {
  double chi2 = 0.0;
  for (const PoseGraphEdge& e : graph.edges) {
    const G2oSe3Factor factor(e.T_from_to, Matrix6d::Identity());
    const Vector6d err = factor.Error(graph.vertices.at(e.from), graph.vertices.at(e.to));
    chi2 += err.dot(e.information * err);
  }
  return chi2;
}

}  // namespace fusemap
