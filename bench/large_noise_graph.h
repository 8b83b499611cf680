// A large-noise pose graph made from a standard one, seeded: the input's solution (fusemap's
// solver) is taken as the truth; every edge's measurement is the true relative pose perturbed by
// Gaussian noise (rotation vector sigma [rad] per axis, translation sigma [m] per axis) with the
// matching information (g2o's units: the quaternion's vector part is half the angle), and the
// initial poses are the noisy odometry (edges i -> i+1) chained from the first vertex. With large
// rotation noise that start is far from the optimum, as in SE-Sync's sphere_bignoise graphs.
//
// With `stated_information` the sigmas are not used: each edge keeps the information its file
// states (times `information_scale`) and its noise is drawn at that information, in g2o's error
// coordinates: the error at the truth, e = [p, vec(q)] of Z^-1 * T_i^-1 * T_j, is exactly the
// draw e ~ N(0, Omega^-1), so the edges' chi^2 at the truth is chi^2 with 6 dof in the stated
// units. A draw whose quaternion vector part reaches norm 1 (no rotation has it) is drawn again.
// With `sigmas_from_residuals` the sigmas are the input's own noise as its solution shows it: the
// root mean square of its edges' errors there (translation per axis; rotation per axis, twice the
// quaternion's vector part), corrected for the degrees of freedom the fit absorbs (6 per free
// vertex out of 6 per edge).
#pragma once

#include <Eigen/Cholesky>
#include <cmath>
#include <map>
#include <random>
#include <tuple>
#include <utility>

#include "fusemap/backend/pose_graph.h"
#include "fusemap/backend/pose_graph_solver.h"
#include "fusemap/core/so3.h"

namespace fusemap::bench {

struct LargeNoiseOptions {
  double rot_sigma = 0.05;   ///< [rad]
  double trans_sigma = 0.1;  ///< [m]
  unsigned seed = 1;
  bool stated_information = false;     ///< the noise at each edge's stated information instead
  double information_scale = 1.0;      ///< with stated_information: that information times this
  bool sigmas_from_residuals = false;  ///< the sigmas estimated from the input's solution
};

/// What MakeLargeNoiseGraph reports besides the graph.
struct LargeNoiseInfo {
  PoseGraph truth;  ///< the input's solution, which the noise is drawn around
  int redrawn = 0;  ///< stated_information: draws repeated for a quaternion part of norm >= 1
  double rot_sigma = 0.0;    ///< the sigmas used (without stated_information) [rad]
  double trans_sigma = 0.0;  ///< [m]
};

/// The per-axis noise of a solved graph's edges: {rotation [rad], translation [m]} (see above).
inline std::pair<double, double> ResidualSigmas(const PoseGraph& solved) {
  double rot2 = 0.0, trans2 = 0.0;
  for (const PoseGraphEdge& e : solved.edges) {
    const SE3 D =
        e.T_from_to.Inverse() * solved.vertices.at(e.from).Inverse() * solved.vertices.at(e.to);
    const Eigen::Vector3d v = D.q.w() < 0.0 ? Eigen::Vector3d(-D.q.vec()) : D.q.vec();
    rot2 += 4.0 * v.squaredNorm();
    trans2 += D.p.squaredNorm();
  }
  const double dof = 3.0 * static_cast<double>(solved.edges.size()) -
                     3.0 * static_cast<double>(solved.vertices.size() - 1);
  if (dof <= 0.0) return {0.0, 0.0};
  return {std::sqrt(rot2 / dof), std::sqrt(trans2 / dof)};
}

/// The noise of one edge in the relative pose's frame (measurement = truth * noise).
inline SE3 DrawEdgeNoise(const PoseGraphEdge& e, const LargeNoiseOptions& o, std::mt19937& rng,
                         std::normal_distribution<double>& normal, int* redrawn) {
  if (!o.stated_information) {
    const Eigen::Vector3d dtheta(normal(rng), normal(rng), normal(rng));
    const Eigen::Vector3d dp(normal(rng), normal(rng), normal(rng));
    return {so3::ExpQ(o.rot_sigma * dtheta), o.trans_sigma * dp};
  }
  const Matrix6d covariance = (o.information_scale * e.information).inverse();
  const Matrix6d L = covariance.llt().matrixL();
  for (;;) {
    Vector6d z;
    for (int i = 0; i < 6; ++i) z[i] = normal(rng);
    const Vector6d err = L * z;
    const double v2 = err.tail<3>().squaredNorm();
    if (v2 >= 1.0) {
      ++*redrawn;
      continue;
    }
    // The error's pose D = Z^-1 * T_true; Z = T_true * D^-1 makes the error at the truth `err`.
    const Eigen::Quaterniond q(std::sqrt(1.0 - v2), err[3], err[4], err[5]);
    return SE3(q, err.head<3>()).Inverse();
  }
}

inline PoseGraph MakeLargeNoiseGraph(PoseGraph graph, const LargeNoiseOptions& options,
                                     LargeNoiseInfo* info = nullptr) {
  SolvePoseGraph(graph);  // the truth
  LargeNoiseOptions o = options;
  if (o.sigmas_from_residuals && !o.stated_information) {
    std::tie(o.rot_sigma, o.trans_sigma) = ResidualSigmas(graph);
  }
  std::mt19937 rng(o.seed);
  std::normal_distribution<double> normal(0.0, 1.0);
  Matrix6d information = Matrix6d::Zero();
  information.topLeftCorner<3, 3>().diagonal().setConstant(1.0 / (o.trans_sigma * o.trans_sigma));
  information.bottomRightCorner<3, 3>().diagonal().setConstant(4.0 / (o.rot_sigma * o.rot_sigma));
  PoseGraph noisy = graph;
  noisy.projected_information = 0;
  noisy.projected_information_lines.clear();
  int redrawn = 0;
  std::map<int, SE3> odometry;  // from -> the measurement of the edge from -> from + 1
  for (PoseGraphEdge& e : noisy.edges) {
    const SE3 truth = graph.vertices.at(e.from).Inverse() * graph.vertices.at(e.to);
    e.T_from_to = truth * DrawEdgeNoise(e, o, rng, normal, &redrawn);
    e.information =
        o.stated_information ? Matrix6d(o.information_scale * e.information) : information;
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
  if (info) {
    info->truth = std::move(graph);
    info->redrawn = redrawn;
    info->rot_sigma = o.rot_sigma;
    info->trans_sigma = o.trans_sigma;
  }
  return noisy;
}

}  // namespace fusemap::bench
