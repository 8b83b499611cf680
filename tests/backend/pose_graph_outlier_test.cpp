// False loop closures on a small pose graph whose stated noise is 100 times looser than its
// real noise (as on parking-garage): GNC with the gate in the loops' re-estimated noise drops the
// false loops and stays within 2x the clean graph's error; the Cauchy loss (scale 1, stated
// units) keeps them and is pulled off.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "fusemap/backend/pose_graph_solver.h"
#include "fusemap/core/so3.h"

namespace fusemap {
namespace {

constexpr int kLaps = 4, kPerLap = 60;

/// Poses on a 20 m circle driven kLaps times (0.3 m higher each lap).
std::vector<SE3> Truth() {
  std::vector<SE3> t;
  for (int k = 0; k < kLaps * kPerLap; ++k) {
    const double a = 2.0 * M_PI * k / kPerLap;
    t.emplace_back(so3::ExpQ(Eigen::Vector3d(0.0, 0.0, a + M_PI / 2)),
                   Eigen::Vector3d(20.0 * std::cos(a), 20.0 * std::sin(a), 0.3 * k / kPerLap));
  }
  return t;
}

/// Odometry and a loop every 3rd pose to the lap before, measured with sigma 1 cm / 0.5 mrad
/// and stated with information 1 (sigma 1 m / 1 rad); the vertices chained from the odometry.
PoseGraph NoisyGraph(const std::vector<SE3>& truth, uint32_t seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> n(0.0, 1.0);
  auto measure = [&](int i, int j) {
    const Vector6d d = (Vector6d() << 0.01 * n(rng), 0.01 * n(rng), 0.01 * n(rng), 5e-4 * n(rng),
                        5e-4 * n(rng), 5e-4 * n(rng))
                           .finished();
    PoseGraphEdge e;
    e.from = i;
    e.to = j;
    e.T_from_to = RetractRight(truth[i].Inverse() * truth[j], d);
    e.information = Matrix6d::Identity();
    return e;
  };
  PoseGraph g;
  g.vertices[0] = truth[0];
  for (int k = 1; k < static_cast<int>(truth.size()); ++k) {
    g.edges.push_back(measure(k - 1, k));
    g.vertices[k] = g.vertices[k - 1] * g.edges.back().T_from_to;
  }
  for (int k = kPerLap; k < static_cast<int>(truth.size()); k += 3)
    g.edges.push_back(measure(k - kPerLap, k));
  return g;
}

/// False loops (10 % of the true ones) between poses at least 50 apart, each measured as a
/// look-alike place would be: within 3 m and 20 deg of the identity.
void AddFalseLoops(PoseGraph& g, int count, uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_int_distribution<int> pick(0, static_cast<int>(g.vertices.size()) - 1);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  while (count > 0) {
    const int i = pick(rng), j = pick(rng);
    if (j - i < 50) continue;
    PoseGraphEdge e;
    e.from = i;
    e.to = j;
    e.T_from_to = SE3(so3::ExpQ(Eigen::Vector3d(0.0, 0.0, 0.35 * u(rng))),
                      Eigen::Vector3d(2.0 * u(rng), 2.0 * u(rng), 0.3 * u(rng)));
    e.information = Matrix6d::Identity();
    g.edges.push_back(e);
    --count;
  }
}

double Ape(const PoseGraph& g, const std::vector<SE3>& truth) {
  double sq = 0.0;
  for (const auto& [id, T] : g.vertices) sq += (T.p - truth[id].p).squaredNorm();
  return std::sqrt(sq / static_cast<double>(truth.size()));
}

TEST(PoseGraphOutliers, GncDropsFalseLoopsWhereTheStatedNoiseIsTooLoose) {
  const std::vector<SE3> truth = Truth();
  const PoseGraph clean = NoisyGraph(truth, 7);
  const int true_loops = static_cast<int>(clean.edges.size() - (truth.size() - 1));
  PoseGraph plain = clean;
  SolvePoseGraph(plain);
  const double clean_ape = Ape(plain, truth);

  PoseGraph noisy = clean;
  AddFalseLoops(noisy, true_loops / 10, 11);
  PoseGraph gnc = noisy, cauchy = noisy;
  PoseGraphSolveOptions go;
  go.loop_gnc = true;
  go.gnc_scale = PoseGraphSolveOptions::GncScale::kLoops;
  const PoseGraphResult rg = SolvePoseGraph(gnc, go);
  PoseGraphSolveOptions co;
  co.loop_cauchy_scale = 1.0;
  SolvePoseGraph(cauchy, co);
  const double gnc_ape = Ape(gnc, truth), cauchy_ape = Ape(cauchy, truth);
  RecordProperty("clean_ape_mm", static_cast<int>(std::lround(1e3 * clean_ape)));
  RecordProperty("gnc_ape_mm", static_cast<int>(std::lround(1e3 * gnc_ape)));
  RecordProperty("cauchy_ape_mm", static_cast<int>(std::lround(1e3 * cauchy_ape)));
  RecordProperty("gnc_dropped", rg.gnc_rejected);
  // At least as many loops dropped as there are false ones.
  EXPECT_GE(rg.gnc_rejected, true_loops / 10);
  // Within 2x the clean error with GNC, beyond it with the Cauchy loss.
  EXPECT_LT(gnc_ape, 2.0 * clean_ape) << "clean " << clean_ape << " m";
  EXPECT_GT(cauchy_ape, 2.0 * clean_ape) << "clean " << clean_ape << " m";
}

TEST(PoseGraphOutliers, GncKeepsACleanGraphsSolution) {
  const std::vector<SE3> truth = Truth();
  PoseGraph plain = NoisyGraph(truth, 3), gnc = plain;
  SolvePoseGraph(plain);
  PoseGraphSolveOptions go;
  go.loop_gnc = true;  // stated units: every loop is far within the gate
  const PoseGraphResult r = SolvePoseGraph(gnc, go);
  EXPECT_EQ(r.gnc_rejected, 0);
  EXPECT_LT(Ape(gnc, truth), Ape(plain, truth) * (1.0 + 1e-3));
}

}  // namespace
}  // namespace fusemap
