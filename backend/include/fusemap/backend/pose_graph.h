// A 3-D pose graph as g2o files hold it (VERTEX_SE3:QUAT, EDGE_SE3:QUAT, FIX), and reading and
// writing it. The edge information is in g2o's units: [translation, quaternion vector part].
#pragma once

#include <istream>
#include <map>
#include <ostream>
#include <set>
#include <string>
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

struct G2oReadOptions {
  /// Refuse an information matrix that is not positive definite (InputError at its line) instead
  /// of projecting it with ProjectInformation. One without any positive eigenvalue, or not
  /// finite, is refused either way.
  bool strict_information = false;
};

/// Parses g2o text. `name` is used in error messages. Throws InputError(name, line, reason) for a
/// malformed line, an unsupported tag, a duplicate vertex, an edge to a missing vertex (reported
/// at the edge's line), a self-edge, a zero quaternion, or an information matrix that is not
/// positive definite and cannot be projected (or, with options.strict_information, any that is
/// not positive definite). Blank lines and lines starting with '#' are skipped.
PoseGraph ParseG2o(std::istream& in, const std::string& name, const G2oReadOptions& options = {});
/// Reads a g2o file; throws InputError when it cannot be opened or parsed.
PoseGraph ReadG2o(const std::string& path, const G2oReadOptions& options = {});

/// Writes g2o text with enough digits to read back the same doubles.
void WriteG2o(std::ostream& out, const PoseGraph& graph);
void WriteG2o(const std::string& path, const PoseGraph& graph);

/// chi^2 = sum e^T Omega e with g2o's EDGE_SE3:QUAT error (see G2oSe3Factor).
double PoseGraphChi2(const PoseGraph& graph);

}  // namespace fusemap
