// Reading and writing g2o pose graphs, and every kind of bad input naming its line.
#include "fusemap/io/g2o.h"

#include <gtest/gtest.h>

#include <sstream>

#include "fusemap/core/error.h"
#include "test_support.h"

namespace fusemap {
namespace {

const char* kInfo = "1 0 0 0 0 0 1 0 0 0 0 1 0 0 0 4 0 0 4 0 4";

std::string Good() {
  return std::string("# a comment\n") +
         "VERTEX_SE3:QUAT 0 0 0 0 0 0 0 1\n"
         "VERTEX_SE3:QUAT 1 1 0 0 0 0 0.0998334 0.995004\n"
         "\n"
         "EDGE_SE3:QUAT 0 1 1 0 0 0 0 0.0998334 0.995004 " +
         kInfo +
         "\n"
         "FIX 0\n";
}

PoseGraph Parse(const std::string& text) {
  std::istringstream in(text);
  return ParseG2o(in, "test.g2o");
}

/// The InputError's line of parsing `text`, or -1 when it parses.
int ErrorLine(const std::string& text, std::string* reason = nullptr,
              const G2oReadOptions& options = {}) {
  try {
    std::istringstream in(text);
    ParseG2o(in, "test.g2o", options);
  } catch (const InputError& e) {
    EXPECT_EQ(e.file(), "test.g2o");
    if (reason) *reason = e.reason();
    return e.line();
  }
  return -1;
}

TEST(G2oIo, ParsesVerticesEdgesAndFix) {
  const PoseGraph g = Parse(Good());
  ASSERT_EQ(g.vertices.size(), 2u);
  ASSERT_EQ(g.edges.size(), 1u);
  EXPECT_EQ(g.fixed, std::set<int>{0});
  EXPECT_NEAR(g.vertices.at(1).p.x(), 1.0, 1e-15);
  EXPECT_NEAR(g.vertices.at(1).q.norm(), 1.0, 1e-15);
  EXPECT_EQ(g.edges[0].line, 5);
  EXPECT_DOUBLE_EQ(g.edges[0].information(3, 3), 4.0);
  EXPECT_DOUBLE_EQ(g.edges[0].information(0, 0), 1.0);
  EXPECT_TRUE(g.edges[0].information.isApprox(g.edges[0].information.transpose()));
}

TEST(G2oIo, WriteThenReadGivesTheSameGraph) {
  const PoseGraph g = Parse(Good());
  std::ostringstream out;
  WriteG2o(out, g);
  const PoseGraph h = Parse(out.str());
  ASSERT_EQ(h.vertices.size(), g.vertices.size());
  ASSERT_EQ(h.edges.size(), g.edges.size());
  EXPECT_EQ(h.fixed, g.fixed);
  for (const auto& [id, T] : g.vertices) {
    EXPECT_EQ(h.vertices.at(id).p, T.p);
    EXPECT_EQ(h.vertices.at(id).q.coeffs(), T.q.coeffs());
  }
  EXPECT_EQ(h.edges[0].information, g.edges[0].information);
  EXPECT_EQ(h.edges[0].T_from_to.q.coeffs(), g.edges[0].T_from_to.q.coeffs());
}

TEST(G2oIo, MalformedLinesNameTheirLine) {
  std::string reason;
  EXPECT_EQ(ErrorLine("VERTEX_SE3:QUAT 0 0 0 0 0 0 0 1\nVERTEX_SE3:QUAT 1 0 0 0 0 0 1\n", &reason),
            2);
  EXPECT_NE(reason.find("expected 7 numbers, found 6"), std::string::npos) << reason;
  EXPECT_EQ(ErrorLine("VERTEX_SE3:QUAT 0 0 0 abc 0 0 0 1\n", &reason), 1);
  EXPECT_NE(reason.find("'abc'"), std::string::npos) << reason;
  EXPECT_EQ(ErrorLine("VERTEX_SE3:QUAT x 0 0 0 0 0 0 1\n"), 1);
  EXPECT_EQ(ErrorLine("VERTEX_SE3:QUAT 0 0 0 0 0 0 0 1 5\n"), 1);
  EXPECT_EQ(ErrorLine("VERTEX_SE3:QUAT 0 0 0 nan 0 0 0 1\n"), 1);
  EXPECT_EQ(ErrorLine("VERTEX_SE3:QUAT 0 0 0 0 0 0 0 0\n", &reason), 1);
  EXPECT_NE(reason.find("zero norm"), std::string::npos) << reason;
  EXPECT_EQ(ErrorLine(Good() + "EDGE_SE3:QUAT 0 1 1 0 0 0 0 0 1 1 2 3\n"), 7);
  EXPECT_EQ(ErrorLine(Good() + "VERTEX_SE2 3 0 0 0\n", &reason), 7);
  EXPECT_NE(reason.find("unsupported tag 'VERTEX_SE2'"), std::string::npos) << reason;
  EXPECT_EQ(ErrorLine(Good() + "VERTEX_SE3:QUAT 1 0 0 0 0 0 0 1\n", &reason), 7);
  EXPECT_NE(reason.find("duplicate vertex id 1"), std::string::npos) << reason;
  EXPECT_EQ(ErrorLine(Good() + "FIX\n"), 7);
}

TEST(G2oIo, EdgeToAMissingVertexNamesTheEdgeLine) {
  std::string reason;
  const std::string text = Good() + "EDGE_SE3:QUAT 1 7 1 0 0 0 0 0 1 " + kInfo + "\n";
  EXPECT_EQ(ErrorLine(text, &reason), 7);
  EXPECT_NE(reason.find("missing vertex 7"), std::string::npos) << reason;
  EXPECT_EQ(ErrorLine(Good() + "FIX 9\n", &reason), 7);
  EXPECT_EQ(ErrorLine(Good() + "EDGE_SE3:QUAT 1 1 1 0 0 0 0 0 1 " + kInfo + "\n", &reason), 7);
  EXPECT_NE(reason.find("to itself"), std::string::npos) << reason;
}

TEST(G2oIo, InformationNotPositiveDefiniteIsRejectedWhenStrict) {
  std::string reason;
  G2oReadOptions strict;
  strict.strict_information = true;
  // Last diagonal entry negative.
  const std::string text =
      Good() + "EDGE_SE3:QUAT 1 0 1 0 0 0 0 0 1 1 0 0 0 0 0 1 0 0 0 0 1 0 0 0 4 0 0 4 0 -4\n";
  EXPECT_EQ(ErrorLine(text, &reason, strict), 7);
  EXPECT_NE(reason.find("not positive definite"), std::string::npos) << reason;
  // Positive diagonal but indefinite (off-diagonal larger than the diagonal).
  const std::string text2 =
      Good() + "EDGE_SE3:QUAT 1 0 1 0 0 0 0 0 1 1 5 0 0 0 0 1 0 0 0 0 1 0 0 0 4 0 0 4 0 4\n";
  EXPECT_EQ(ErrorLine(text2, nullptr, strict), 7);
  EXPECT_EQ(ErrorLine(text2), -1);  // projected by default
}

TEST(G2oIo, QuaternionsOffUnitLengthAreRefusedNamingTheLine) {
  // Overflowing squares once normalized to 0 0 0 0 (written back, then unreadable).
  std::string reason;
  EXPECT_EQ(ErrorLine(Good() + "VERTEX_SE3:QUAT 2 0 0 0 1e200 1e200 0 0\n", &reason), 7);
  EXPECT_NE(reason.find("norm"), std::string::npos) << reason;
  EXPECT_EQ(ErrorLine(Good() + "VERTEX_SE3:QUAT 2 0 0 0 0 0 1e308 1\n", &reason), 7);
  EXPECT_EQ(ErrorLine(Good() + "EDGE_SE3:QUAT 1 0 0 0 0 1e200 1e200 0 0 " + kInfo + "\n", &reason),
            7);
  EXPECT_NE(reason.find("EDGE_SE3:QUAT"), std::string::npos) << reason;
  EXPECT_EQ(ErrorLine(Good() + "VERTEX_SE3:QUAT 2 0 0 0 0 0 0 2\n", &reason), 7);
  EXPECT_NE(reason.find("accepted: 1 +- 0.001"), std::string::npos) << reason;
  // Rounded to a few digits, as text files hold them: normalized.
  const PoseGraph g = Parse(Good() + "VERTEX_SE3:QUAT 2 0 0 0 0 0 0.0998 0.9954\n");
  EXPECT_NEAR(g.vertices.at(2).q.norm(), 1.0, 1e-15);
}

TEST(G2oIo, MissingFileIsAnInputError) {
  EXPECT_THROW(ReadG2o("/nonexistent/graph.g2o"), InputError);
}

TEST(G2oIo, ReadsTheStandardBenchmarks) {
  FUSEMAP_REQUIRE_DATA("posegraph/parking-garage.g2o");
  const PoseGraph g = ReadG2o((test::DataDir() / "posegraph/parking-garage.g2o").string());
  EXPECT_EQ(g.vertices.size(), 1661u);
  EXPECT_EQ(g.edges.size(), 6275u);
  // Every benchmark graph holds unit quaternions to within the accepted tolerance (measured: the
  // largest | |q| - 1 | is 1.9e-6, in cubicle.g2o).
  for (const char* name : {"cubicle", "sphere2500", "torus3D", "smallGrid3D", "tinyGrid3D"}) {
    const auto path = test::DataDir() / "posegraph" / (std::string(name) + ".g2o");
    if (!std::filesystem::exists(path)) continue;
    try {
      ReadG2o(path.string());
    } catch (const InputError& e) {
      EXPECT_EQ(e.reason().find("quaternion"), std::string::npos) << e.what();
    }
  }
}

}  // namespace
}  // namespace fusemap
