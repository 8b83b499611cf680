// g2o pose graphs (io/src/g2o.cpp): ParseG2o on the bytes as text.
#include <sstream>

#include "fusemap/io/g2o.h"
#include "fuzz_support.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace fusemap;
  std::istringstream in{std::string(fuzz::AsText(data, size))};
  PoseGraph graph;
  if (!fuzz::TypedErrorOrResult([&] { graph = ParseG2o(in, "fuzz.g2o"); })) return 0;
  for (const auto& [id, T] : graph.vertices) {
    fuzz::RequireFinite(T.p, "vertex position");
    fuzz::RequireFinite(T.q.coeffs(), "vertex quaternion");
    fuzz::Require(std::abs(T.q.norm() - 1.0) < 1e-9, "vertex quaternion is not unit");
  }
  for (const PoseGraphEdge& e : graph.edges) {
    fuzz::Require(graph.vertices.count(e.from) && graph.vertices.count(e.to),
                  "edge to a missing vertex");
    fuzz::RequireFinite(e.T_from_to.p, "edge translation");
    fuzz::RequireFinite(e.T_from_to.q.coeffs(), "edge quaternion");
    fuzz::Require(std::abs(e.T_from_to.q.norm() - 1.0) < 1e-9, "edge quaternion is not unit");
    fuzz::RequireFinite(e.information, "information matrix");
  }
  for (const int id : graph.fixed) {
    fuzz::Require(graph.vertices.count(id) > 0, "FIX of a missing vertex");
  }
  return 0;
}
