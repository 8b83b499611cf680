#include "fusemap/preintegration/imu_samples.h"

#include <gtest/gtest.h>

#include <cmath>

#include "fusemap/core/error.h"
#include "fusemap/preintegration/imu_preintegration.h"

namespace fusemap {
namespace {

using Eigen::Vector3d;

std::vector<ImuSample> Ramp() {
  std::vector<ImuSample> s;
  for (int k = 0; k <= 10; ++k) {
    ImuSample x;
    x.t_ns = k * 10'000'000;  // 100 Hz
    x.acc = Vector3d(k, 2.0 * k, 9.81);
    x.gyro = Vector3d(0.01 * k, 0, 0);
    s.push_back(x);
  }
  return s;
}

TEST(SliceImu, InterpolatesBothEnds) {
  const auto slice = SliceImu(Ramp(), 15'000'000, 42'500'000);
  ASSERT_EQ(slice.size(), 5u);  // 15 | 20 30 40 | 42.5
  EXPECT_EQ(slice.front().t_ns, 15'000'000);
  EXPECT_DOUBLE_EQ(slice.front().acc.x(), 1.5);
  EXPECT_EQ(slice.back().t_ns, 42'500'000);
  EXPECT_DOUBLE_EQ(slice.back().acc.y(), 8.5);
}

TEST(SliceImu, KeepsExactSamplesAtTheEnds) {
  const auto slice = SliceImu(Ramp(), 20'000'000, 40'000'000);
  ASSERT_EQ(slice.size(), 3u);
  EXPECT_DOUBLE_EQ(slice.front().acc.x(), 2.0);
  EXPECT_DOUBLE_EQ(slice.back().acc.x(), 4.0);
}

TEST(SliceImu, RejectsIntervalsOutsideTheSamples) {
  EXPECT_THROW(SliceImu(Ramp(), -1, 50'000'000), Error);
  EXPECT_THROW(SliceImu(Ramp(), 0, 100'000'001), Error);
  EXPECT_THROW(SliceImu(Ramp(), 50'000'000, 50'000'000), Error);
  EXPECT_THROW(SliceImu({}, 0, 1), Error);
}

TEST(Preintegration, RejectsRepeatedAndBackwardStamps) {
  auto s = Ramp();
  s[4].t_ns = s[3].t_ns;
  EXPECT_THROW(ImuPreintegration::FromSamples(s, ImuNoise{}, Vector3d::Zero(), Vector3d::Zero()),
               Error);
  s = Ramp();
  s[4].t_ns = s[2].t_ns;
  EXPECT_THROW(ImuPreintegration::FromSamples(s, ImuNoise{}, Vector3d::Zero(), Vector3d::Zero()),
               Error);
}

TEST(Preintegration, RejectsNaNSamplesAndBadNoise) {
  auto s = Ramp();
  s[5].gyro.y() = std::nan("");
  EXPECT_THROW(ImuPreintegration::FromSamples(s, ImuNoise{}, Vector3d::Zero(), Vector3d::Zero()),
               NumericError);
  ImuNoise bad;
  bad.gyro_white = -1.0;
  try {
    ImuPreintegration p(bad, Vector3d::Zero(), Vector3d::Zero());
    FAIL() << "negative density accepted";
  } catch (const ConfigError& e) {
    EXPECT_EQ(e.field(), "imu.noise.gyro_white");
  }
  EXPECT_THROW(
      ImuPreintegration::FromSamples({Ramp()[0]}, ImuNoise{}, Vector3d::Zero(), Vector3d::Zero()),
      Error);
}

}  // namespace
}  // namespace fusemap
