// A large-noise pose graph made from a standard one, seeded: the input's solution (fusemap's
// solver) is taken as the truth; every edge's measurement is the true relative pose perturbed by
// Gaussian noise (rotation vector sigma [rad] per axis, translation sigma [m] per axis) with the
// matching information (g2o's units: the quaternion's vector part is half the angle), and the
// initial poses are the noisy odometry (edges i -> i+1) chained from the first vertex. With large
// rotation noise that start is far from the optimum, as in SE-Sync's sphere_bignoise graphs.
#pragma once

#include <map>
#include <random>

#include "fusemap/backend/pose_graph.h"
#include "fusemap/backend/pose_graph_solver.h"
#include "fusemap/core/so3.h"

namespace fusemap::bench {

struct LargeNoiseOptions {
  double rot_sigma = 0.05;   ///< [rad]
  double trans_sigma = 0.1;  ///< [m]
  unsigned seed = 1;
};

inline PoseGraph MakeLargeNoiseGraph(PoseGraph graph, const LargeNoiseOptions& o) {
  SolvePoseGraph(graph);  // the truth
  std::mt19937 rng(o.seed);
  std::normal_distribution<double> normal(0.0, 1.0);
  Matrix6d information = Matrix6d::Zero();
  information.topLeftCorner<3, 3>().diagonal().setConstant(1.0 / (o.trans_sigma * o.trans_sigma));
  information.bottomRightCorner<3, 3>().diagonal().setConstant(4.0 / (o.rot_sigma * o.rot_sigma));
  PoseGraph noisy = graph;
  noisy.projected_information = 0;
  noisy.projected_information_lines.clear();
  std::map<int, SE3> odometry;  // from -> the measurement of the edge from -> from + 1
  for (PoseGraphEdge& e : noisy.edges) {
    const SE3 truth = graph.vertices.at(e.from).Inverse() * graph.vertices.at(e.to);
    const Eigen::Vector3d dtheta(normal(rng), normal(rng), normal(rng));
    const Eigen::Vector3d dp(normal(rng), normal(rng), normal(rng));
    e.T_from_to = truth * SE3(so3::ExpQ(o.rot_sigma * dtheta), o.trans_sigma * dp);
    e.information = information;
    e.information_projected = false;
    e.line = 0;
    if (e.to == e.from + 1 && !odometry.count(e.from)) odometry.emplace(e.from, e.T_from_to);
  }
  auto it = noisy.vertices.begin();
  SE3 T = it->second;
  for (++it; it != noisy.vertices.end(); ++it) {
    const auto step = odometry.find(it->first - 1);
    T = step != odometry.end() ? T * step->second : graph.vertices.at(it->first);
    it->second = T;
  }
  return noisy;
}

}  // namespace fusemap::bench
