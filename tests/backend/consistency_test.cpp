// The key-frame graph's consistency figures (chi^2 per factor type against its dimension and its
// redundancy) on graphs with noise drawn at the stated covariances, and the calibration of the
// covariance scales (lidar, loop, IMU, wheel) from the residuals.
#include <gtest/gtest.h>

#include <cmath>
#include <iostream>
#include <map>
#include <random>
#include <string>

#include "fusemap/backend/calibration_gate.h"
#include "fusemap/backend/keyframe_graph.h"
#include "fusemap/core/error.h"
#include "fusemap/core/so3.h"
#include "fusemap/testing/simulated_drive.h"

namespace fusemap {
namespace {

// Quantile of chi^2(k) by Wilson-Hilferty (a fraction of a percent for k >= 50).
using calibration_gate::Chi2Quantile;

SE3 Perturbed(const SE3& T, const Vector6d& e) {
  return SE3(T.q * so3::ExpQ(e.tail<3>()), T.p + T.q * e.head<3>());
}

Vector6d Draw(std::mt19937& rng, double sigma_p, double sigma_theta) {
  std::normal_distribution<double> n(0.0, 1.0);
  Vector6d e;
  for (int i = 0; i < 3; ++i) e(i) = sigma_p * n(rng);
  for (int i = 3; i < 6; ++i) e(i) = sigma_theta * n(rng);
  return e;
}

// A straight chain with a pose prior on key frame 0 and two independent measurements of every
// step with the same covariance: lidar odometry and external odometry. The solution averages
// them, so each type keeps half its dimension (redundancy = dof / 2) and the prior none.
struct TwinChain {
  static constexpr int kFrames = 40;
  static constexpr double kSigmaP = 0.05, kSigmaTheta = 0.004;
  std::unique_ptr<KeyFrameGraph> graph;

  explicit TwinChain(uint32_t seed) {
    std::mt19937 rng(seed);
    KeyFrameGraphConfig c;
    c.use.imu = false;  // poses only
    graph = std::make_unique<KeyFrameGraph>(c);
    Matrix6d cov = Matrix6d::Zero();
    cov.diagonal() << Eigen::Vector3d::Constant(kSigmaP * kSigmaP),
        Eigen::Vector3d::Constant(kSigmaTheta * kSigmaTheta);
    std::vector<SE3> truth;
    for (int k = 0; k < kFrames; ++k) {
      truth.emplace_back(so3::ExpQ(Eigen::Vector3d(0.0, 0.0, 0.05 * k)),
                         Eigen::Vector3d(2.0 * k, 0.1 * k * k, 0.0));
      NavState s;
      s.t_ns = 100'000'000LL * k;
      s.p = truth.back().p + Eigen::Vector3d(0.3, -0.2, 0.1);
      s.q = truth.back().q;
      graph->AddKeyFrame(s);
    }
    NavState prior;
    const SE3 T0 = Perturbed(truth[0], Draw(rng, kSigmaP, kSigmaTheta));
    prior.p = T0.p;
    prior.q = T0.q;
    graph->AddPrior(0, prior, cov, Matrix9d::Identity());
    for (int k = 1; k < kFrames; ++k) {
      const SE3 step = truth[k - 1].Inverse() * truth[k];
      graph->AddLidarOdometry(k - 1, k, Perturbed(step, Draw(rng, kSigmaP, kSigmaTheta)), cov);
      graph->AddOdometry(k - 1, k, {Perturbed(step, Draw(rng, kSigmaP, kSigmaTheta)), cov});
    }
  }
};

TEST(KeyFrameGraphConsistency, TwoEqualMeasurementsOfEachStepShareTheirDimension) {
  constexpr int kTrials = 200;
  double chi2_lidar = 0.0, chi2_odometry = 0.0, chi2_prior = 0.0;
  int dof_lidar = 0, dof_odometry = 0;
  for (int trial = 0; trial < kTrials; ++trial) {
    TwinChain chain(static_cast<uint32_t>(100 + trial));
    chain.graph->Optimize(SolveKind::kBatch);
    const ConsistencyReport r = chain.graph->Consistency(/*redundancy=*/trial == 0);
    const FactorTypeConsistency& lidar = r.by_type.at("lidar");
    const FactorTypeConsistency& odometry = r.by_type.at("odometry");
    const FactorTypeConsistency& prior = r.by_type.at("prior");
    EXPECT_EQ(lidar.factors, TwinChain::kFrames - 1);
    EXPECT_EQ(lidar.dof, 6 * (TwinChain::kFrames - 1));
    EXPECT_EQ(prior.factors, 1);  // the speed-bias prior stays out with the IMU off
    EXPECT_EQ(prior.dof, 6);
    EXPECT_DOUBLE_EQ(lidar.chi2, lidar.robust_chi2);  // no robust loss on lidar odometry
    if (trial == 0) {
      // 6 parameters per key frame; Hutchinson's estimate (lidar, odometry: 234 rows)
      // within 5 % of the dimension, the prior's (6 rows) exact.
      EXPECT_EQ(r.parameters, 6 * TwinChain::kFrames);
      EXPECT_NEAR(lidar.redundancy, 0.5 * lidar.dof, 0.05 * lidar.dof);
      EXPECT_NEAR(odometry.redundancy, 0.5 * odometry.dof, 0.05 * odometry.dof);
      EXPECT_NEAR(prior.redundancy, 0.0, 1e-9);  // the prior only holds the gauge
      double total = 0.0;
      int dof = 0;
      for (const auto& [name, c] : r.by_type) {
        total += c.redundancy;
        dof += c.dof;
      }
      EXPECT_NEAR(total, dof - r.parameters, 0.05 * dof);
    }
    chi2_lidar += lidar.chi2;
    chi2_odometry += odometry.chi2;
    chi2_prior += prior.chi2;
    dof_lidar += lidar.dof;
    dof_odometry += odometry.dof;
  }
  // Each type's chi^2 / dof -> 1/2 (m - n_absorbed = m / 2); over 200 trials its standard
  // deviation is ~0.005, the tolerance 0.03. The prior is absorbed whole: chi^2 ~ 0.
  EXPECT_NEAR(chi2_lidar / dof_lidar, 0.5, 0.03);
  EXPECT_NEAR(chi2_odometry / dof_odometry, 0.5, 0.03);
  EXPECT_LT(chi2_prior / (6.0 * kTrials), 1e-6);
  std::cout << "chi2/dof over " << kTrials << " trials: lidar " << chi2_lidar / dof_lidar
            << ", odometry " << chi2_odometry / dof_odometry << " (expected 0.5)\n";
}

SimulatedDriveOptions Drive(int frames, uint32_t seed) {
  SimulatedDriveOptions o;
  o.num_keyframes = frames;
  o.radius_m = 15.0;
  o.speed_mps = 5.0;  // a lap is ~75 key frames
  o.loop_every = 3;
  o.seed = seed;
  return o;
}

std::unique_ptr<KeyFrameGraph> GraphOf(const SimulatedDrive& d) {
  KeyFrameGraphConfig c;
  c.T_b_l = d.options.T_b_l;
  c.p_b_a = d.options.p_b_a;
  c.loop_loss = RobustLoss::kNone;  // Gaussian noise, Gaussian model
  auto g = std::make_unique<KeyFrameGraph>(c);
  for (int k = 0; k < d.options.num_keyframes; ++k) AddToGraph(d, k, *g);
  return g;
}

// Every factor type of a simulated drive (noise at the stated covariances): summed over runs,
// each type's chi^2 lies in the 99.9 % band of chi^2(redundancy). The IMU factors, far more
// precise over a step than the lidar odometry, keep only ~0.3 % of their dimension: their chi^2 /
// dof is ~0.003 however right their noise is, and too few redundant dimensions remain to test it.
TEST(KeyFrameGraphConsistency, SimulatedDriveResidualsMatchTheirRedundancy) {
  constexpr int kRuns = 6;
  std::map<std::string, double> chi2, redundancy, dof;
  for (int run = 0; run < kRuns; ++run) {
    const SimulatedDrive d = SimulateDrive(Drive(120, 300 + run));
    auto g = GraphOf(d);
    g->Optimize(SolveKind::kBatch);
    g->Optimize(SolveKind::kBatch);  // after re-linearization of the IMU factors
    for (const auto& [name, c] : g->Consistency().by_type) {
      chi2[name] += c.chi2;
      redundancy[name] += c.redundancy;
      dof[name] += c.dof;
    }
  }
  for (const char* name : {"lidar", "gnss", "loop", "imu"}) {
    const double k = redundancy[name];
    std::cout << name << ": chi2/dof " << chi2[name] / dof[name] << ", chi2/redundancy "
              << chi2[name] / k << " (redundancy " << k / dof[name] << " of dof " << dof[name]
              << ")\n";
    if (std::string(name) == "imu") continue;
    ASSERT_GT(k, 50.0) << name;
    EXPECT_GT(chi2[name], Chi2Quantile(k, -3.29)) << name;
    EXPECT_LT(chi2[name], Chi2Quantile(k, 3.29)) << name;
    EXPECT_LT(chi2[name] / dof[name], chi2[name] / k) << name;
  }
}

// The graph is told 4x the lidar covariance and 1/4 the loop covariance the noise has: the
// calibration brings both scales back to ~1 and chi^2 / redundancy to ~1.
TEST(KeyFrameGraphConsistency, CalibrationRecoversMisstatedCovarianceScales) {
  const SimulatedDrive d = SimulateDrive(Drive(240, 41));
  auto g = GraphOf(d);
  g->SetCovarianceScale(FactorType::kLidar, 4.0);
  g->SetCovarianceScale(FactorType::kLoop, 0.25);
  g->Optimize(SolveKind::kBatch);
  g->Optimize(SolveKind::kBatch);
  const ConsistencyReport before = g->Consistency();
  const size_t solves = g->reports().size();
  const auto rounds =
      g->CalibrateCovarianceScales({FactorType::kLidar, FactorType::kLoop}, /*max_rounds=*/6);
  ASSERT_FALSE(rounds.empty());
  EXPECT_GT(g->reports().size(), solves);  // every round that moved a scale solved again
  const ConsistencyReport after = g->Consistency();
  // Lidar: ~1300 redundant dimensions, a standard deviation of the scale of ~4 %; loops
  // (~55 factors): ~19 %. Tolerances 12 % and 50 %.
  EXPECT_NEAR(g->CovarianceScale(FactorType::kLidar), 1.0, 0.12);
  EXPECT_NEAR(g->CovarianceScale(FactorType::kLoop), 1.0, 0.5);
  for (const char* name : {"lidar", "loop"}) {
    EXPECT_NEAR(rounds.back().chi2_per_redundancy.at(name), 1.0, 0.05) << name;
    EXPECT_LE(rounds.back().outliers.at(name), 3) << name;  // the 99.9 % gate: ~0.1 % of them
    std::cout << name << ": chi2/redundancy "
              << before.by_type.at(name).robust_chi2_per_redundancy() << " -> "
              << after.by_type.at(name).robust_chi2_per_redundancy() << ", scale "
              << after.by_type.at(name).covariance_scale << " after " << rounds.size()
              << " rounds\n";
  }
}

// The IMU factors of the simulated drive keep ~0.3 % of their dimension: below the calibration's
// floor (a quarter of it), so a misstated IMU scale is left as configured while the lidar scale
// next to it is estimated.
TEST(KeyFrameGraphConsistency, CalibrationLeavesATypeWithoutRedundancyAlone) {
  const SimulatedDrive d = SimulateDrive(Drive(120, 43));
  auto g = GraphOf(d);
  g->SetCovarianceScale(FactorType::kImu, 4.0);
  g->SetCovarianceScale(FactorType::kLidar, 4.0);
  g->Optimize(SolveKind::kBatch);
  g->Optimize(SolveKind::kBatch);
  const auto rounds =
      g->CalibrateCovarianceScales({FactorType::kLidar, FactorType::kImu}, /*max_rounds=*/4);
  ASSERT_FALSE(rounds.empty());
  EXPECT_EQ(rounds.back().chi2_per_redundancy.count("imu"), 0u);
  EXPECT_DOUBLE_EQ(g->CovarianceScale(FactorType::kImu), 4.0);
  EXPECT_NEAR(g->CovarianceScale(FactorType::kLidar), 1.0, 0.2);
  EXPECT_DOUBLE_EQ(g->Consistency(false).by_type.at("imu").covariance_scale, 4.0);
}

TEST(KeyFrameGraphConsistency, CovarianceScalesForEveryTypeButThePrior) {
  KeyFrameGraph g{KeyFrameGraphConfig{}};
  g.SetCovarianceScale(FactorType::kImu, 2.0);
  g.SetCovarianceScale(FactorType::kWheel, 0.5);
  g.SetCovarianceScale(FactorType::kGnss, 3.0);
  g.SetCovarianceScale(FactorType::kGnssError, 0.25);
  EXPECT_DOUBLE_EQ(g.CovarianceScale(FactorType::kImu), 2.0);
  EXPECT_DOUBLE_EQ(g.CovarianceScale(FactorType::kWheel), 0.5);
  EXPECT_DOUBLE_EQ(g.CovarianceScale(FactorType::kGnss), 3.0);
  EXPECT_DOUBLE_EQ(g.CovarianceScale(FactorType::kGnssError), 0.25);
  EXPECT_THROW(g.SetCovarianceScale(FactorType::kPrior, 2.0), Error);
  EXPECT_THROW(g.SetCovarianceScale(FactorType::kLidar, 0.0), ConfigError);
  EXPECT_THROW(g.SetCovarianceScale(FactorType::kLoop, std::nan("")), ConfigError);
  EXPECT_THROW(g.CalibrateCovarianceScales({FactorType::kPrior}, 2), Error);
  EXPECT_TRUE(g.Consistency().by_type.empty());
}

}  // namespace
}  // namespace fusemap
