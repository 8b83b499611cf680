#include "fusemap/io/g2o.h"

#include <cmath>
#include <fstream>
#include <iomanip>
#include <limits>
#include <sstream>

#include "fusemap/core/error.h"
#include "fusemap/core/information_projection.h"
#include "fusemap/core/unit_quaternion.h"

namespace fusemap {
namespace {

constexpr const char* kVertexTag = "VERTEX_SE3:QUAT";
constexpr const char* kEdgeTag = "EDGE_SE3:QUAT";
constexpr const char* kFixTag = "FIX";

/// Reads exactly n finite numbers from the rest of the line; throws naming what was expected.
std::vector<double> ReadNumbers(std::istringstream& ss, size_t n, const std::string& name, int line,
                                const std::string& what) {
  std::vector<double> values;
  values.reserve(n);
  std::string token;
  while (ss >> token) {
    char* end = nullptr;
    const double v = std::strtod(token.c_str(), &end);
    if (end == token.c_str() || *end != '\0') {
      throw InputError(name, line, what + ": '" + token + "' is not a number");
    }
    if (!std::isfinite(v))
      throw InputError(name, line, what + ": value '" + token + "' is not finite");
    values.push_back(v);
  }
  if (values.size() != n) {
    throw InputError(name, line,
                     what + ": expected " + std::to_string(n) + " numbers, found " +
                         std::to_string(values.size()));
  }
  return values;
}

int ReadId(std::istringstream& ss, const std::string& name, int line, const std::string& what) {
  std::string token;
  if (!(ss >> token)) throw InputError(name, line, what + ": missing vertex id");
  char* end = nullptr;
  const long id = std::strtol(token.c_str(), &end, 10);
  if (end == token.c_str() || *end != '\0' || id < 0 || id > std::numeric_limits<int>::max()) {
    throw InputError(name, line, what + ": '" + token + "' is not a vertex id");
  }
  return static_cast<int>(id);
}

SE3 PoseFromValues(const std::vector<double>& v, const std::string& name, int line,
                   const std::string& what) {
  const Eigen::Quaterniond q =
      UnitQuaternionFromFile(v[6], v[3], v[4], v[5], name, line, what + ": quaternion");
  return {q, Eigen::Vector3d(v[0], v[1], v[2])};
}

// EDGE_SE3:QUAT from to x y z qx qy qz qw, then the upper triangle of the 6x6 information; one
// that is not positive definite is projected (or refused when strict).
PoseGraphEdge ParseEdge(std::istringstream& ss, const std::string& name, int line,
                        const std::string& tag, const G2oReadOptions& options, PoseGraph* graph) {
  PoseGraphEdge e;
  e.line = line;
  e.from = ReadId(ss, name, line, tag);
  e.to = ReadId(ss, name, line, tag);
  const std::vector<double> v = ReadNumbers(ss, 7 + 21, name, line, tag);
  if (e.from == e.to)
    throw InputError(name, line, "edge from vertex " + std::to_string(e.from) + " to itself");
  e.T_from_to = PoseFromValues(v, name, line, tag);
  int k = 7;
  for (int r = 0; r < 6; ++r) {
    for (int c = r; c < 6; ++c) {
      e.information(r, c) = v[k];
      e.information(c, r) = v[k];
      ++k;
    }
  }
  if (!IsPositiveDefinite<6>(e.information)) {
    const std::string edge =
        "information matrix of edge " + std::to_string(e.from) + " -> " + std::to_string(e.to);
    if (options.strict_information)
      throw InputError(name, line, edge + " is not positive definite");
    if (ProjectInformation(e.information) != InformationCheck::kProjected) {
      throw InputError(name, line, edge + " has no positive eigenvalue to keep");
    }
    e.information_projected = true;
    if (graph->projected_information++ < 10) graph->projected_information_lines.push_back(line);
  }
  return e;
}

// The ids of a FIX line, each with the line it came from.
void ParseFix(std::istringstream& ss, const std::string& name, int line, const std::string& tag,
              std::vector<int>* fix_ids, std::vector<int>* fix_lines) {
  std::string token;
  bool any = false;
  while (ss >> token) {
    std::istringstream one(token);
    fix_ids->push_back(ReadId(one, name, line, tag));
    fix_lines->push_back(line);
    any = true;
  }
  if (!any) throw InputError(name, line, "FIX: missing vertex id");
}

// Every edge and FIX names vertices the file holds.
void CheckReferences(const std::string& name, const std::vector<int>& fix_ids,
                     const std::vector<int>& fix_lines, PoseGraph* graph) {
  for (const PoseGraphEdge& e : graph->edges) {
    for (const int id : {e.from, e.to}) {
      if (!graph->vertices.count(id)) {
        throw InputError(name, e.line,
                         "edge " + std::to_string(e.from) + " -> " + std::to_string(e.to) +
                             " refers to missing vertex " + std::to_string(id));
      }
    }
  }
  for (size_t k = 0; k < fix_ids.size(); ++k) {
    if (!graph->vertices.count(fix_ids[k])) {
      throw InputError(name, fix_lines[k],
                       "FIX refers to missing vertex " + std::to_string(fix_ids[k]));
    }
    graph->fixed.insert(fix_ids[k]);
  }
}

}  // namespace

PoseGraph ParseG2o(std::istream& in, const std::string& name, const G2oReadOptions& options) {
  PoseGraph graph;
  std::string text;
  int line = 0;
  std::vector<int> fix_lines;
  std::vector<int> fix_ids;
  while (std::getline(in, text)) {
    ++line;
    std::istringstream ss(text);
    std::string tag;
    if (!(ss >> tag) || tag[0] == '#') continue;
    if (tag == kVertexTag) {
      const int id = ReadId(ss, name, line, tag);
      const SE3 T = PoseFromValues(ReadNumbers(ss, 7, name, line, tag), name, line, tag);
      if (!graph.vertices.emplace(id, T).second) {
        throw InputError(name, line, "duplicate vertex id " + std::to_string(id));
      }
    } else if (tag == kEdgeTag) {
      graph.edges.push_back(ParseEdge(ss, name, line, tag, options, &graph));
    } else if (tag == kFixTag) {
      ParseFix(ss, name, line, tag, &fix_ids, &fix_lines);
    } else {
      throw InputError(name, line,
                       "unsupported tag '" + tag + "' (fusemap reads " + kVertexTag + ", " +
                           kEdgeTag + " and " + kFixTag + ")");
    }
  }
  if (in.bad()) throw InputError(name, line, "read error");
  CheckReferences(name, fix_ids, fix_lines, &graph);
  return graph;
}

PoseGraph ReadG2o(const std::string& path, const G2oReadOptions& options) {
  std::ifstream in(path);
  if (!in) throw InputError(path, 0, "cannot open file");
  return ParseG2o(in, path, options);
}

void WriteG2o(std::ostream& out, const PoseGraph& graph) {
  out << std::setprecision(std::numeric_limits<double>::max_digits10);
  const auto write_pose = [&out](const SE3& T) {
    out << T.p.x() << ' ' << T.p.y() << ' ' << T.p.z() << ' ' << T.q.x() << ' ' << T.q.y() << ' '
        << T.q.z() << ' ' << T.q.w();
  };
  for (const auto& [id, T] : graph.vertices) {
    out << kVertexTag << ' ' << id << ' ';
    write_pose(T);
    out << '\n';
  }
  for (const PoseGraphEdge& e : graph.edges) {
    out << kEdgeTag << ' ' << e.from << ' ' << e.to << ' ';
    write_pose(e.T_from_to);
    for (int r = 0; r < 6; ++r) {
      for (int c = r; c < 6; ++c) out << ' ' << e.information(r, c);
    }
    out << '\n';
  }
  for (const int id : graph.fixed) out << kFixTag << ' ' << id << '\n';
}

void WriteG2o(const std::string& path, const PoseGraph& graph) {
  std::ofstream out(path);
  if (!out) throw InputError(path, 0, "cannot open file for writing");
  WriteG2o(out, graph);
  out.flush();
  if (!out) throw InputError(path, 0, "write failed");
}

}  // namespace fusemap
