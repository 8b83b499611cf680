// A 3-D pose graph: vertices with poses, relative-pose edges with their information, fixed
// vertices. The edge information is in g2o's units: [translation, quaternion vector part]
// (io/g2o.h reads and writes the files; backend/pose_graph.h evaluates chi^2).
#pragma once

#include <map>
#include <set>
#include <vector>

#include "fusemap/core/se3.h"

namespace fusemap {

struct PoseGraphEdge {
  int from = 0;
  int to = 0;
  SE3 T_from_to;                                ///< measured relative pose
  Matrix6d information = Matrix6d::Identity();  ///< Omega over [p, vec(q)] (g2o's error)
  int line = 0;                                 ///< line in the source file (0 when built in code)
  bool information_projected = false;           ///< read as not positive definite and projected
};

struct PoseGraph {
  std::map<int, SE3> vertices;  ///< id -> T_w_v
  std::vector<PoseGraphEdge> edges;
  std::set<int> fixed;  ///< ids of FIX vertices
  /// Edges whose information matrix was read as not positive definite and projected
  /// (ProjectInformation); the first few of their lines.
  int projected_information = 0;
  std::vector<int> projected_information_lines;
};

}  // namespace fusemap
