// With an odometry prior, a scan that cannot be registered is placed by the prior's motion as a
// key frame (counted apart, never as registered or skipped) and tracking goes on in the same
// local map; without a prior, or with place_by_prior off, the same scans are skipped and start a
// new segment. A registration the prior's stated noise cannot explain is not taken.
#include <gtest/gtest.h>

#include <random>

#include "fusemap/frontend/odometry.h"
#include "room_scan.h"

namespace fusemap::frontend {
namespace {

// Scattered points: no plane of the map matches them.
LidarScan NoiseScan(int64_t t_ns, uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(-30.f, 30.f);
  LidarScan s;
  s.t_ns = s.t_start_ns = s.t_end_ns = t_ns;
  for (int i = 0; i < 3000; ++i) s.points.push_back({u(rng), u(rng), u(rng)});
  return s;
}

struct DriveResult {
  std::vector<OdometryStep> steps;
  OdometryWarnings warnings;
  std::vector<KeyFrame> keyframes;
};

// Ten scans 0.3 m apart along x, scans 3-5 unregistrable; the prior (in a frame of its own) is
// the truth.
DriveResult Drive(bool with_prior, bool place_by_prior) {
  OdometryOptions o;
  o.deskew = false;
  o.min_range = 0.5;
  o.place_by_prior = place_by_prior;
  LidarOdometry odo(o);
  const SE3 G(Eigen::Quaterniond(Eigen::AngleAxisd(0.7, Eigen::Vector3d::UnitZ())),
              Eigen::Vector3d(5.0, -3.0, 1.0));
  DriveResult r;
  for (int i = 0; i < 10; ++i) {
    const int64_t t = 1'000'000'000 + static_cast<int64_t>(i) * 100'000'000;
    const double x = 0.3 * i;
    const SE3 prior = G * SE3(Eigen::Quaterniond::Identity(), Eigen::Vector3d(x, 0.0, 0.0));
    const bool noise = i >= 3 && i <= 5;
    const LidarScan scan = noise ? NoiseScan(t, 40 + i) : RoomScan(t, {x, 0, 0}, 7 + i);
    r.steps.push_back(odo.Process(scan, {}, with_prior ? &prior : nullptr));
  }
  r.warnings = odo.warnings();
  r.keyframes = odo.keyframes();
  return r;
}

TEST(PlaceByPrior, UnregistrableScansArePlacedByThePriorAndCountedApart) {
  const DriveResult r = Drive(true, true);
  for (int i = 0; i < 10; ++i) {
    const OdometryStep& s = r.steps[static_cast<size_t>(i)];
    if (i >= 3 && i <= 5) {
      EXPECT_EQ(s.status, ScanStatus::kPlacedByPrior) << i;
      EXPECT_NE(s.warning, ScanWarning::kNone) << i;  // why it was not registered
      ASSERT_TRUE(s.keyframe) << i;
      const KeyFrame& kf = r.keyframes[static_cast<size_t>(s.keyframe_id)];
      EXPECT_TRUE(kf.placed_by_prior) << i;
      // The prior's motion from the last placed scan, whose registration noise it carries.
      EXPECT_NEAR(s.T_w_l.p.x(), 0.3 * i, 0.03) << i;
      EXPECT_LT(std::abs(s.T_w_l.p.y()) + std::abs(s.T_w_l.p.z()), 0.03) << i;
    } else if (i > 0) {
      EXPECT_EQ(s.status, ScanStatus::kTracked) << i;
      EXPECT_NEAR(s.T_w_l.p.x(), 0.3 * i, 0.03) << i;
      if (s.keyframe) {
        EXPECT_FALSE(r.keyframes[static_cast<size_t>(s.keyframe_id)].placed_by_prior);
      }
    }
  }
  EXPECT_EQ(r.warnings.placed_by_prior, 3);
  EXPECT_EQ(r.warnings.total(), 0);  // none skipped
  EXPECT_EQ(r.warnings.segments, 1);
  EXPECT_EQ(r.keyframes.back().segment, 0);
}

TEST(PlaceByPrior, OffOrWithoutAPriorTheScansAreSkippedAndANewSegmentStarts) {
  for (const bool with_prior : {true, false}) {
    const DriveResult r = Drive(with_prior, /*place_by_prior=*/with_prior ? false : true);
    int skipped = 0;
    for (const OdometryStep& s : r.steps) {
      EXPECT_NE(s.status, ScanStatus::kPlacedByPrior);
      if (s.status == ScanStatus::kSkipped) ++skipped;
    }
    // The three scattered scans at least; the new segment they start is a scattered scan too,
    // so room scans fail after it until the next new segment (as in odometry_recovery_test).
    EXPECT_GE(skipped, 3) << with_prior;
    EXPECT_EQ(r.warnings.placed_by_prior, 0) << with_prior;
    EXPECT_EQ(r.warnings.total(), skipped) << with_prior;
    EXPECT_GE(r.warnings.new_segment, 1) << with_prior;
    EXPECT_EQ(r.warnings.segments, 1 + r.warnings.new_segment) << with_prior;
    for (const KeyFrame& kf : r.keyframes) EXPECT_FALSE(kf.placed_by_prior);
  }
}

TEST(PlaceByPrior, ARegistrationThePriorsNoiseCannotExplainIsNotTaken) {
  // The prior says scan 2 moved 0.6 m further than it did: the registration finds the truth,
  // 0.6 m from the prior's prediction, beyond the 99.9 % bound of 0.1 m / 1 deg (0.47 m).
  for (const bool gate : {true, false}) {
    OdometryOptions o;
    o.deskew = false;
    o.min_range = 0.5;
    if (gate) {
      o.prior_sigma_translation = 0.1;
      o.prior_sigma_rotation_deg = 1.0;
    }
    LidarOdometry odo(o);
    const std::vector<double> truth = {0.0, 0.3, 0.6}, prior_x = {0.0, 0.3, 1.2};
    OdometryStep last;
    for (size_t i = 0; i < truth.size(); ++i) {
      const int64_t t = 1'000'000'000 + static_cast<int64_t>(i) * 100'000'000;
      const SE3 prior(Eigen::Quaterniond::Identity(), Eigen::Vector3d(prior_x[i], 0.0, 0.0));
      last = odo.Process(RoomScan(t, {truth[i], 0, 0}, 7 + static_cast<uint32_t>(i)), {}, &prior);
    }
    if (gate) {
      EXPECT_EQ(last.status, ScanStatus::kPlacedByPrior);
      EXPECT_EQ(last.warning, ScanWarning::kImplausibleJump);
      EXPECT_NEAR(last.T_w_l.p.x(), 1.2, 0.03);  // the prior's word, flagged as such
    } else {
      EXPECT_EQ(last.status, ScanStatus::kTracked);
      EXPECT_NEAR(last.T_w_l.p.x(), 0.6, 0.03);
    }
  }
}

}  // namespace
}  // namespace fusemap::frontend
