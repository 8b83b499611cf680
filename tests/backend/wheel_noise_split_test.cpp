// The encoder factor's chi^2 split by noise source (wheel_noise_split.h): the parts add up to
// the factor's chi^2 and the shares to its dimension, and an error along one direction lands in
// the density of that direction.
#include "fusemap/backend/wheel_noise_split.h"

#include <gtest/gtest.h>

#include <memory>
#include <vector>

namespace fusemap {
namespace {

/// 1 s straight along x at 10 m/s (100 Hz), gyro at rest.
std::shared_ptr<OdometerPreintegration> StraightSecond() {
  std::vector<OdometerSample> samples;
  for (int k = 0; k <= 100; ++k) {
    OdometerSample s;
    s.t_ns = k * 10'000'000LL;
    s.speed = 10.0;
    samples.push_back(s);
  }
  OdometerNoise noise;
  noise.speed = 0.005;
  noise.lateral = 0.05;
  noise.vertical = 0.02;
  return std::make_shared<OdometerPreintegration>(OdometerPreintegration::FromSamples(
      samples, noise, SE3::Identity(), Eigen::Vector3d::Zero()));
}

struct Blocks {
  double pose_i[7] = {0, 0, 0, 0, 0, 0, 1};
  double speed_bias[9] = {};
  double pose_j[7] = {10, 0, 0, 0, 0, 0, 1};
  const double* all[3] = {pose_i, speed_bias, pose_j};
};

double Chi2(const OdometerFactor& f, const Blocks& b, double scale) {
  double r[3];
  f.Evaluate(b.all, r, nullptr);
  return (r[0] * r[0] + r[1] * r[1] + r[2] * r[2]) / scale;
}

TEST(WheelNoiseSplit, PartsAddUpToTheChi2AndTheSharesToTheDimension) {
  const OdometerFactor f(StraightSecond(), OdometerFactor::Mode::kPositionOnly, false);
  Blocks b;
  b.pose_j[0] = 10.01;
  b.pose_j[1] = -0.03;
  b.pose_j[2] = 0.02;
  for (const double scale : {1.0, 0.25}) {
    const auto split = WheelNoiseSplit(f, b.all, scale);
    ASSERT_EQ(split.size(), 4u);
    double chi2 = 0.0, share = 0.0;
    for (const auto& [name, part] : split) {
      chi2 += part.chi2;
      share += part.share;
    }
    EXPECT_NEAR(chi2, Chi2(f, b, scale), 1e-9 * chi2);
    EXPECT_NEAR(share, 3.0, 1e-9);
  }
}

TEST(WheelNoiseSplit, AnErrorAlongOneAxisLandsInThatAxisDensity) {
  const OdometerFactor f(StraightSecond(), OdometerFactor::Mode::kPositionOnly, false);
  const char* names[3] = {"forward", "lateral", "vertical"};
  for (int axis = 0; axis < 3; ++axis) {
    Blocks b;
    b.pose_j[axis] += 0.01;
    const auto split = WheelNoiseSplit(f, b.all, 1.0);
    // Driving straight the axes do not mix: each direction is its own density's but for the
    // gyro's white noise carried sideways by the speed (0.0028 of a dimension here, the default
    // 1.7e-4 rad/s/sqrt(Hz) at 10 m/s over 1 s; the forward axis has none of it).
    EXPECT_GT(split.at(names[axis]).chi2, 0.99 * Chi2(f, b, 1.0)) << names[axis];
    EXPECT_NEAR(split.at(names[axis]).share, 1.0, 0.01) << names[axis];
    EXPECT_LT(split.at("gyro").share, 0.01);
  }
}

}  // namespace
}  // namespace fusemap
