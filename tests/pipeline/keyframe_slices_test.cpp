// The key frame's IMU and wheel slices that the front end cuts once: the back end must get from
// them exactly what it got when it sliced the whole log itself (the same samples, bit for bit,
// and the same reason when the log does not cover the span).
#include <gtest/gtest.h>

#include <cmath>

#include "fusemap/core/error.h"
#include "fusemap/preintegration/imu_samples.h"
#include "sensor_slices.h"

namespace fusemap::pipeline {
namespace {

// 200 Hz IMU and 50 Hz encoder over [1 s, 3 s], stamps off the key-frame grid.
SensorLog Log() {
  SensorLog log;
  for (int64_t i = 0; i <= 400; ++i) {
    ImuSample s;
    s.t_ns = 1'000'000'000 + i * 5'000'000 + 1'234;
    const double x = static_cast<double>(i);
    s.acc = Eigen::Vector3d(0.1 * std::sin(0.1 * x), 0.2, 9.81);
    s.gyro = Eigen::Vector3d(0.01, -0.02 * std::cos(0.07 * x), 0.3);
    log.imu.push_back(s);
  }
  for (int64_t i = 0; i <= 100; ++i) {
    log.wheel.push_back(
        {1'000'000'000 + i * 20'000'000 + 777, 2.0 + 0.01 * static_cast<double>(i)});
  }
  return log;
}

void ExpectSameImu(const std::vector<ImuSample>& a, const std::vector<ImuSample>& b) {
  ASSERT_EQ(a.size(), b.size());
  for (size_t i = 0; i < a.size(); ++i) {
    EXPECT_EQ(a[i].t_ns, b[i].t_ns);
    EXPECT_EQ(a[i].acc, b[i].acc);
    EXPECT_EQ(a[i].gyro, b[i].gyro);
  }
}

TEST(KeyFrameSlices, GiveWhatSlicingTheWholeLogGave) {
  const SensorLog log = Log();
  const int64_t t0 = 1'500'000'000, t1 = 1'812'345'678;
  const KeyFrameSlices s = CutKeyFrameSlices(log, true, true, t0, t1);
  ASSERT_TRUE(s.cut);
  EXPECT_TRUE(s.imu_error.empty() && s.odometer_error.empty());
  ExpectSameImu(SliceImu(s.imu, t0, t1), SliceImu(log.imu, t0, t1));
  // A view of the log's samples, from the last one before t0 to the first one after t1.
  ASSERT_FALSE(s.imu.empty());
  EXPECT_GE(s.imu.begin(), log.imu.data());
  EXPECT_LE(s.imu.end(), log.imu.data() + log.imu.size());
  EXPECT_LT(s.imu.front().t_ns, t0);
  EXPECT_GT(s.imu.back().t_ns, t1);
  EXPECT_GT(s.imu[1].t_ns, t0);                 // one sample before t0, no more
  EXPECT_LT(s.imu[s.imu.size() - 2].t_ns, t1);  // one after t1
  const std::vector<OdometerSample> whole = SliceOdometer(log.imu, log.wheel, t0, t1);
  ASSERT_EQ(s.odometer.size(), whole.size());
  for (size_t i = 0; i < whole.size(); ++i) {
    EXPECT_EQ(s.odometer[i].t_ns, whole[i].t_ns);
    EXPECT_EQ(s.odometer[i].gyro, whole[i].gyro);
    EXPECT_EQ(s.odometer[i].speed, whole[i].speed);
  }
  // The wheel speeds stamped within the span, as they are.
  ASSERT_FALSE(s.wheel.empty());
  EXPECT_GE(s.wheel.front().t_ns, t0);
  EXPECT_LE(s.wheel.back().t_ns, t1);
  EXPECT_EQ(s.wheel.size(), 16u);  // 1.52 s ... 1.82 s at 50 Hz
  // A view into the log's wheel speeds, not a copy.
  EXPECT_GE(s.wheel.begin(), log.wheel.data());
  EXPECT_LE(s.wheel.end(), log.wheel.data() + log.wheel.size());
}

TEST(KeyFrameSlices, CarryTheReasonWhenTheLogDoesNotCoverTheSpan) {
  const SensorLog log = Log();
  const int64_t t0 = 2'900'000'000, t1 = 3'200'000'000;  // past the last IMU sample
  const KeyFrameSlices s = CutKeyFrameSlices(log, true, true, t0, t1);
  EXPECT_TRUE(s.imu.empty());
  try {
    SliceImu(log.imu, t0, t1);
    FAIL() << "SliceImu accepted a span the samples do not cover";
  } catch (const Error& e) {
    EXPECT_EQ(s.imu_error, e.what());
    EXPECT_EQ(s.odometer_error, e.what());  // SliceOdometer checks the IMU first
  }
}

TEST(KeyFrameSlices, CutOnlyWhatTheLogHas) {
  const SensorLog log = Log();
  const KeyFrameSlices s = CutKeyFrameSlices(log, true, false, 1'500'000'000, 1'600'000'000);
  EXPECT_FALSE(s.imu.empty());
  EXPECT_TRUE(s.odometer.empty() && s.wheel.empty() && s.odometer_error.empty());
}

TEST(SamplesWithin, KeepsTheSamplesInTheClosedInterval) {
  const SensorLog log = Log();
  const SampleSpan<WheelSpeed> w = SamplesWithin(log.wheel, log.wheel[3].t_ns, log.wheel[7].t_ns);
  ASSERT_EQ(w.size(), 5u);
  EXPECT_EQ(w.front().t_ns, log.wheel[3].t_ns);
  EXPECT_EQ(w.back().t_ns, log.wheel[7].t_ns);
  EXPECT_EQ(w.begin(), &log.wheel[3]);  // a view into the log, not a copy
  EXPECT_TRUE(SamplesWithin(log.wheel, log.wheel[7].t_ns + 1, log.wheel[8].t_ns - 1).empty());
}

}  // namespace
}  // namespace fusemap::pipeline
