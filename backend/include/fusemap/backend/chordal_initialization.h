// A start for pose graphs whose initial guess is poor (large odometry noise): rotations first, by
// the chordal relaxation (minimize sum_ij w_ij |R_j - R_i R_ij|_F^2 over unconstrained 3x3
// matrices, a linear least-squares problem, then project each onto SO(3)), then translations
// with those rotations held, minimizing g2o's translation error with each edge's translation
// information (linear again). Held vertices keep their poses and anchor both systems.
//
// w_ij is the mean of the diagonal of the rotation block of the edge's information. Vertices that
// no edge ties to a held vertex are kept near their given poses by a weak prior (1e-12 of the
// mean edge weight of each system), which also keeps both systems positive definite.
#pragma once

#include <map>
#include <set>

#include "fusemap/backend/pose_graph.h"

namespace fusemap {

/// The poses (id -> T_w_v) of every vertex of `graph` after the chordal rotation and the linear
/// translation initialization, holding the vertices in `held` at their poses in the graph.
/// Throws NumericError when a linear system cannot be factored.
std::map<int, SE3> ChordalInitialization(const PoseGraph& graph, const std::set<int>& held);

}  // namespace fusemap
