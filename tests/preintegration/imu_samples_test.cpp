#include "fusemap/preintegration/imu_samples.h"

#include <gtest/gtest.h>

#include <cmath>
#include <utility>
#include <vector>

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

TEST(ImuCovering, ViewsWhatSliceImuReads) {
  const std::vector<ImuSample> ramp = Ramp();
  for (const auto& [t_i, t_j] : {std::pair<int64_t, int64_t>{15'000'000, 42'500'000},
                                 {20'000'000, 40'000'000},
                                 {0, 100'000'000},
                                 {1, 2}}) {
    const SampleSpan<ImuSample> cover = ImuCovering(ramp, t_i, t_j);
    EXPECT_GE(cover.begin(), ramp.data());  // a view into the stream
    EXPECT_LE(cover.end(), ramp.data() + ramp.size());
    EXPECT_LE(cover.front().t_ns, t_i);
    EXPECT_GE(cover.back().t_ns, t_j);
    const std::vector<ImuSample> a = SliceImu(cover, t_i, t_j), b = SliceImu(ramp, t_i, t_j);
    ASSERT_EQ(a.size(), b.size());
    for (size_t k = 0; k < a.size(); ++k) {
      EXPECT_EQ(a[k].t_ns, b[k].t_ns);
      EXPECT_EQ(a[k].acc, b[k].acc);
      EXPECT_EQ(a[k].gyro, b[k].gyro);
    }
  }
  EXPECT_EQ(ImuCovering(ramp, 20'000'000, 40'000'000).size(), 3u);
  EXPECT_EQ(ImuCovering(ramp, 15'000'000, 42'500'000).size(), 5u);  // 10 .. 50 ms
  EXPECT_THROW(ImuCovering(ramp, 50'000'000, 200'000'000), Error);
}

// Between (the view, the ends interpolated inside) and the moving FromSamples give the bits of
// FromSamples on a copied slice.
TEST(Preintegration, BetweenAndTheMovingFromSamplesMatchTheCopyingOne) {
  const std::vector<ImuSample> ramp = Ramp();
  const ImuNoise noise;
  const Vector3d ba(0.01, -0.02, 0.03), bg(0.001, 0.002, -0.001);
  const std::vector<ImuSample> slice = SliceImu(ramp, 15'000'000, 42'500'000);
  const ImuPreintegration ref = ImuPreintegration::FromSamples(slice, noise, ba, bg);
  for (const ImuPreintegration& p :
       {ImuPreintegration::Between(ramp, 15'000'000, 42'500'000, noise, ba, bg),
        ImuPreintegration::FromSamples(std::vector<ImuSample>(slice), noise, ba, bg)}) {
    EXPECT_EQ(p.samples().size(), slice.size());
    EXPECT_EQ(p.dt(), ref.dt());
    EXPECT_EQ(p.alpha(), ref.alpha());
    EXPECT_EQ(p.beta(), ref.beta());
    EXPECT_EQ(p.delta_q().coeffs(), ref.delta_q().coeffs());
    EXPECT_EQ(p.covariance(), ref.covariance());
    EXPECT_EQ(p.Jacobian(), ref.Jacobian());
  }
  std::vector<ImuSample> backward = slice;
  std::swap(backward[1], backward[2]);
  EXPECT_THROW(ImuPreintegration::FromSamples(std::move(backward), noise, ba, bg), Error);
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
