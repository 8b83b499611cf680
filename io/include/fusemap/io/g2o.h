// g2o pose-graph files (VERTEX_SE3:QUAT, EDGE_SE3:QUAT, FIX): reading and writing them.
#pragma once

#include <istream>
#include <ostream>
#include <string>

#include "fusemap/core/pose_graph.h"

namespace fusemap {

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

}  // namespace fusemap
