// The lidar odometry covariance calibrated per body axis (KeyFrameGraphConfig::
// calibrate_lidar_axes): a chain whose lidar steps are told the wrong covariance shape, with an
// external odometry of stated noise beside it, gets each axis's scale back, and its poses
// nearer the truth than with one scale for the whole covariance.
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <iostream>
#include <random>

#include "fusemap/backend/keyframe_graph.h"
#include "fusemap/core/error.h"
#include "fusemap/core/so3.h"

namespace fusemap {
namespace {

SE3 Perturbed(const SE3& T, const Vector6d& e) {
  return SE3(T.q * so3::ExpQ(e.tail<3>()), T.p + T.q * e.head<3>());
}

// The stated lidar covariance: correlated translation and rotation (a registration's shape).
Matrix6d StatedLidarCovariance() {
  Vector6d sigma;
  sigma << 0.02, 0.02, 0.01, 0.001, 0.001, 0.002;
  Matrix6d corr = Matrix6d::Identity();
  corr(0, 4) = corr(4, 0) = 0.5;   // forward with pitch
  corr(1, 3) = corr(3, 1) = -0.4;  // lateral with roll
  return sigma.asDiagonal() * corr * sigma.asDiagonal();
}

// The axes' true scales: the variance each adds beyond the axes before it is these times the
// stated one's.
constexpr std::array<double, 6> kTrueScales = {1.0, 4.0, 0.25, 1.0, 16.0, 2.0};

struct Chain {
  static constexpr int kFrames = 1200;
  std::vector<SE3> truth;
  std::unique_ptr<KeyFrameGraph> graph;

  Chain(uint32_t seed, bool by_axis) {
    std::mt19937 rng(seed);
    std::normal_distribution<double> n(0.0, 1.0);
    KeyFrameGraphConfig c;
    c.use.imu = false;  // poses only
    c.calibrate_lidar_axes = by_axis;
    graph = std::make_unique<KeyFrameGraph>(c);
    const Matrix6d P = StatedLidarCovariance();
    // P = L L^T (L lower): L's columns scaled by sqrt(scale) draw the true noise M (S D) M^T.
    const Matrix6d L = P.llt().matrixL();
    Matrix6d L_true = L;
    for (int i = 0; i < 6; ++i) L_true.col(i) *= std::sqrt(kTrueScales[static_cast<size_t>(i)]);
    // The external odometry: stated rightly, about as good as the lidar truly is on each axis,
    // so the lidar keeps about half of each axis's rows.
    Matrix6d odo = Matrix6d::Zero();
    odo.diagonal() << 0.02 * 0.02, 0.04 * 0.04, 0.005 * 0.005, 0.001 * 0.001, 0.004 * 0.004,
        0.003 * 0.003;
    const Matrix6d L_odo = odo.llt().matrixL();
    for (int k = 0; k < kFrames; ++k) {
      truth.emplace_back(so3::ExpQ(Eigen::Vector3d(0.0, 0.01 * std::sin(0.05 * k), 0.02 * k)),
                         Eigen::Vector3d(1.5 * k, 20.0 * std::sin(0.01 * k), 0.0));
      NavState s;
      s.t_ns = 100'000'000LL * k;
      s.p = truth.back().p;
      s.q = truth.back().q;
      graph->AddKeyFrame(s);
    }
    NavState prior;
    prior.p = truth[0].p;
    prior.q = truth[0].q;
    graph->AddPrior(0, prior, 1e-6 * Matrix6d::Identity(), Matrix9d::Identity());
    const auto draw = [&](const Matrix6d& Lc) {
      Vector6d w;
      for (int i = 0; i < 6; ++i) w(i) = n(rng);
      return Vector6d(Lc * w);
    };
    for (int k = 1; k < kFrames; ++k) {
      const SE3 step = truth[k - 1].Inverse() * truth[k];
      graph->AddLidarOdometry(k - 1, k, Perturbed(step, draw(L_true)), P);
      graph->AddOdometry(k - 1, k, {Perturbed(step, draw(L_odo)), odo});
    }
    graph->Optimize(SolveKind::kBatch);
  }

  // RMS error of the estimated steps against the true ones: translation [m], rotation [rad].
  std::pair<double, double> StepRmse() const {
    double t = 0.0, r = 0.0;
    for (int k = 1; k < kFrames; ++k) {
      const SE3 e = (truth[k - 1].Inverse() * truth[k]).Inverse() *
                    (graph->Pose(k - 1).Inverse() * graph->Pose(k));
      t += e.p.squaredNorm();
      r += so3::LogQ(e.q).squaredNorm();
    }
    return {std::sqrt(t / (kFrames - 1)), std::sqrt(r / (kFrames - 1))};
  }
};

TEST(LidarAxisScales, CalibrationRecoversEachAxisAndBeatsOneScale) {
  double t_axes = 0.0, r_axes = 0.0, t_one = 0.0, r_one = 0.0;
  for (uint32_t seed : {11u, 12u, 13u}) {
    Chain axes(seed, true);
    // An axis told 16 times too tight closes on its scale by a few percent per round at the end
    // (its ratio 1.03-1.05 after 10 rounds): 20 rounds here, to test where it settles.
    const auto rounds = axes.graph->CalibrateCovarianceScales({FactorType::kLidar}, 20);
    ASSERT_FALSE(rounds.empty());
    const std::array<double, 6>& s = axes.graph->LidarAxisScales();
    std::cout << "seed " << seed << ": " << rounds.size() << " rounds, last ry ratio "
              << rounds.back().chi2_per_redundancy.at("lidar:ry") << ", axis scales";
    for (size_t i = 0; i < 6; ++i) std::cout << " " << s[i];
    // Each axis keeps about half of its 1199 rows: its scale is known to ~6 % (1 sigma), and
    // to a little more for the trace's Hutchinson estimate. The rounds stop once no scale moves
    // by 2 %, and an axis told far too tight closes on its scale slowly: ry, 16, ends at 13.0,
    // 14.5 and 16.5 on these seeds. Tolerance 20 %.
    for (size_t i = 0; i < 6; ++i) {
      EXPECT_NEAR(s[i] / kTrueScales[i], 1.0, 0.2) << "axis " << i << ", seed " << seed;
    }
    // The overall scale stays where it was: the axes carry the calibration.
    EXPECT_DOUBLE_EQ(axes.graph->CovarianceScale(FactorType::kLidar), 1.0);
    EXPECT_NEAR(rounds.back().chi2_per_redundancy.at("lidar"), 1.0, 0.05);
    Chain one(seed, false);
    one.graph->CalibrateCovarianceScales({FactorType::kLidar}, 20);
    const auto [ta, ra] = axes.StepRmse();
    const auto [to, ro] = one.StepRmse();
    std::cout << "; one scale " << one.graph->CovarianceScale(FactorType::kLidar) << "; step RMSE "
              << ta << " m " << ra << " rad per axis, " << to << " m " << ro
              << " rad with one scale\n";
    t_axes += ta;
    r_axes += ra;
    t_one += to;
    r_one += ro;
  }
  EXPECT_LT(t_axes, t_one);
  EXPECT_LT(r_axes, r_one);
}

TEST(LidarAxisScales, OffLeavesThemAtOneAndBadValuesAreRefused) {
  Chain chain(21, false);
  chain.graph->CalibrateCovarianceScales({FactorType::kLidar}, 3);
  for (const double s : chain.graph->LidarAxisScales()) EXPECT_DOUBLE_EQ(s, 1.0);
  EXPECT_THROW(chain.graph->SetLidarAxisScales({1, 1, 0, 1, 1, 1}), ConfigError);
  EXPECT_THROW(chain.graph->SetLidarAxisScales({1, 1, 1, 1, std::nan(""), 1}), ConfigError);
  // Set by hand, they weight the rows: chi^2 of the lidar factors falls by the row's scale.
  const double before = chain.graph->Consistency(false).by_type.at("lidar").chi2;
  chain.graph->SetLidarAxisScales({2, 2, 2, 2, 2, 2});
  EXPECT_NEAR(chain.graph->Consistency(false).by_type.at("lidar").chi2, 0.5 * before,
              1e-9 * before);
}

}  // namespace
}  // namespace fusemap
