// The lidar-IMU time offset from registered rotations and the gyro (time_offset.h), on attitudes
// of a closed-form motion: the body turns about z with a rate that rises and falls (a car through
// corners) and rolls and pitches a little; the gyro samples that rate at 100 Hz (bias and white
// noise added), the lidar's attitudes at 10 Hz carry a registration-sized error and stamps that
// run `offset` ahead of the IMU's clock.
#include "fusemap/frontend/time_offset.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <vector>

#include "fusemap/core/error.h"
#include "fusemap/core/so3.h"

namespace fusemap::frontend {
namespace {

constexpr double kPi = 3.14159265358979323846;
const Eigen::Vector3d kBias(0.001, -0.002, 0.003);

Eigen::Vector3d Rate(double t, bool turns) {
  if (!turns) return {0.0, 0.0, 0.2};  // a constant turn: the rate never changes
  return {0.02 * std::sin(2 * kPi * t / 3.1), 0.015 * std::cos(2 * kPi * t / 4.3),
          0.3 * std::sin(2 * kPi * t / 9.0)};
}

struct Drive {
  std::vector<StampedAttitude> lidar;
  std::vector<ImuSample> imu;
};

// 62 s of motion integrated at 1 kHz; scans every 0.1 s from 1 s to 61 s (true times).
Drive Simulate(double offset_s, bool turns, uint32_t seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> n(0.0, 1.0);
  const int64_t ms = 1'000'000;
  Drive d;
  Eigen::Quaterniond q = Eigen::Quaterniond::Identity();
  for (int64_t k = 0; k <= 62'000; ++k) {
    const double t = static_cast<double>(k) * 1e-3;
    if (k % 10 == 0) {
      ImuSample s;
      s.t_ns = k * ms;
      s.gyro = Rate(t, turns) + kBias +
               1.7e-4 * std::sqrt(100.0) * Eigen::Vector3d(n(rng), n(rng), n(rng));
      d.imu.push_back(s);
    }
    if (k % 100 == 0 && k >= 1000 && k <= 61'000) {
      const Eigen::Vector3d e = 1e-4 * Eigen::Vector3d(n(rng), n(rng), n(rng));
      d.lidar.push_back({k * ms + static_cast<int64_t>(std::llround(offset_s * 1e9)),
                         (q * so3::ExpQ(e)).normalized()});
    }
    // Mid-point step of the true attitude.
    q = (q * so3::ExpQ(Rate(t + 0.5e-3, turns) * 1e-3)).normalized();
  }
  return d;
}

TEST(TimeOffset, RecoversTheOffsetOfAFewMilliseconds) {
  for (const double offset : {0.004, -0.006, 0.012}) {
    const Drive d = Simulate(offset, true, 1);
    const TimeOffsetEstimate e = EstimateTimeOffset(d.lidar, d.imu);
    ASSERT_TRUE(e.significant) << offset << ": " << e.reason;
    // Within 3 of its own sigma and 0.5 ms (the sigma: about 0.1 ms here).
    EXPECT_NEAR(e.offset_s, offset, std::min(0.0005, 3.0 * e.sigma_s + 1e-5)) << e.sigma_s;
    EXPECT_LT(e.sigma_s, 0.0005);
    EXPECT_LT((e.gyro_bias - kBias).norm(), 2e-5);
    EXPECT_EQ(e.steps, 600);
  }
}

TEST(TimeOffset, NoOffsetIsNotSignificant) {
  const Drive d = Simulate(0.0, true, 2);
  const TimeOffsetEstimate e = EstimateTimeOffset(d.lidar, d.imu);
  EXPECT_FALSE(e.significant);
  EXPECT_EQ(e.offset_s, 0.0);
  EXPECT_LT(std::abs(e.raw_offset_s), 3.0 * e.sigma_s + 1e-5);
}

TEST(TimeOffset, AConstantRateDoesNotDetermineIt) {
  // A shift of a constant rate changes nothing the steps see.
  const Drive d = Simulate(0.01, false, 3);
  const TimeOffsetEstimate e = EstimateTimeOffset(d.lidar, d.imu);
  EXPECT_FALSE(e.significant);
  EXPECT_LT(e.excitation, 1.2);  // what the noise alone gives: 1
  EXPECT_GT(e.sigma_s, 0.002);
  EXPECT_EQ(e.offset_s, 0.0);
  EXPECT_STRNE(e.reason, "");
}

TEST(TimeOffset, AFailedRegistrationIsLeftOut) {
  Drive d = Simulate(0.004, true, 4);
  d.lidar[300].q_w_b = d.lidar[300].q_w_b * so3::ExpQ(Eigen::Vector3d(0.0, 0.0, 0.05));
  const TimeOffsetEstimate e = EstimateTimeOffset(d.lidar, d.imu);
  ASSERT_TRUE(e.significant) << e.reason;
  EXPECT_EQ(e.outliers, 2);  // the steps into and out of the scan
  EXPECT_NEAR(e.offset_s, 0.004, 0.0005);
}

TEST(TimeOffset, BadInputIsAnError) {
  Drive d = Simulate(0.0, true, 5);
  EXPECT_THROW(EstimateTimeOffset({d.lidar.front()}, d.imu), Error);
  std::swap(d.lidar[10], d.lidar[11]);
  EXPECT_THROW(EstimateTimeOffset(d.lidar, d.imu), Error);
  // No IMU: an estimate that says so, not an error.
  EXPECT_FALSE(EstimateTimeOffset(Simulate(0.0, true, 6).lidar, {}).significant);
}

}  // namespace
}  // namespace fusemap::frontend
