// fusemap run on ROS 1 bags with the default configuration: a lidar + IMU bag written here from a
// simulated drive (no topic named anywhere), and the real Husky bag (IMU + wheel + GNSS, no
// lidar) with every fix, with the fixes of the first 60 s only, and without the IMU factor.
#include <gtest/gtest.h>
#include <nav_msgs/Odometry.h>
#include <rosbag/bag.h>
#include <rosbag/view.h>
#include <sensor_msgs/Imu.h>
#include <sensor_msgs/NavSatFix.h>
#include <sensor_msgs/PointCloud2.h>
#include <unistd.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "../support/temp_dir.h"
#include "fusemap/core/conventions.h"
#include "fusemap/io/geodetic.h"
#include "fusemap/io/trajectory_io.h"
#include "fusemap/pipeline/config.h"
#include "fusemap/pipeline/run.h"
#include "fusemap/sim/simulate.h"
#include "ros1_messages.h"
#include "rosbag_tf.h"
#include "sim_test_util.h"
#include "test_support.h"

namespace fusemap::pipeline {
namespace {

namespace fs = std::filesystem;

nlohmann::json ReadJson(const fs::path& p) {
  std::ifstream in(p);
  return nlohmann::json::parse(in);
}

bool HasNote(const RunResult& r, const std::string& part) {
  for (const std::string& n : r.notes) {
    if (n.find(part) != std::string::npos) return true;
  }
  return false;
}

// The sweep as a Velodyne driver writes it: x y z intensity ring and `time` (float32 s after the
// stamp, here the sweep's middle).
sensor_msgs::PointCloud2 ToCloud(const LidarScan& scan) {
  sensor_msgs::PointCloud2 c;
  c.header.stamp.fromNSec(static_cast<uint64_t>(scan.t_ns));
  c.header.frame_id = "velodyne";
  c.height = 1;
  c.width = static_cast<uint32_t>(scan.points.size());
  const char* names[] = {"x", "y", "z", "intensity", "time"};
  for (uint32_t i = 0; i < 5; ++i) {
    sensor_msgs::PointField f;
    f.name = names[i];
    f.offset = 4 * i;
    f.datatype = sensor_msgs::PointField::FLOAT32;
    f.count = 1;
    c.fields.push_back(f);
  }
  c.point_step = 20;
  c.row_step = c.point_step * c.width;
  c.data.resize(c.row_step);
  for (size_t k = 0; k < scan.points.size(); ++k) {
    const LidarPoint& p = scan.points[k];
    const float v[5] = {p.x, p.y, p.z, p.intensity, p.dt_s};
    std::memcpy(&c.data[k * 20], v, 20);
  }
  return c;
}

using test::Tf;

// A simulated drive as a bag with only /points, /imu/data and /tf_static (imu_link -> velodyne).
struct SimBag {
  fs::path path;
  sim::SimResult sim;
};
SimBag WriteLidarImuBag(double length_m, bool with_fixes = false) {
  sim::SimConfig c = sim::test::ShortDrive(11, length_m);
  c.city.stationary_start_s = 1.0;
  SimBag out{test::TempDir("fusemap_pipeline_bag", with_fixes ? "lidar_imu_fix" : "lidar_imu") /
                 "drive.bag",
             sim::SimulateDrive(c)};
  rosbag::Bag bag(out.path.string(), rosbag::bagmode::Write);
  ros::Time t0;
  t0.fromNSec(static_cast<uint64_t>(out.sim.imu.front().t_ns));
  rosbag_detail::TfMessage tf;
  tf.transforms = {Tf("imu_link", "velodyne", out.sim.T_b_l, t0)};
  bag.write("/tf_static", t0, tf);
  for (const ImuSample& s : out.sim.imu) {
    sensor_msgs::Imu m;
    m.header.stamp.fromNSec(static_cast<uint64_t>(s.t_ns));
    m.header.frame_id = "imu_link";
    m.linear_acceleration.x = s.acc.x();
    m.linear_acceleration.y = s.acc.y();
    m.linear_acceleration.z = s.acc.z();
    m.angular_velocity.x = s.gyro.x();
    m.angular_velocity.y = s.gyro.y();
    m.angular_velocity.z = s.gyro.z();
    bag.write("/imu/data", m.header.stamp, m);
  }
  for (size_t k = 0; with_fixes && k < out.sim.gnss.size(); ++k) {
    const GnssFix& f = out.sim.gnss[k].fix;
    sensor_msgs::NavSatFix m;
    m.header.stamp.fromNSec(static_cast<uint64_t>(f.t_ns));
    m.header.frame_id = "imu_link";  // antenna at the IMU: p_b_a from /tf_static is zero
    m.status.status = sensor_msgs::NavSatStatus::STATUS_FIX;
    m.latitude = f.lat_deg;
    m.longitude = f.lon_deg;
    m.altitude = f.alt_m;
    for (int i = 0; i < 9; ++i) m.position_covariance[i] = f.cov_enu(i / 3, i % 3);
    m.position_covariance_type = sensor_msgs::NavSatFix::COVARIANCE_TYPE_KNOWN;
    bag.write("/fix", m.header.stamp, m);
  }
  for (size_t k = 0; k < out.sim.sweeps.size(); ++k) {
    const sensor_msgs::PointCloud2 cloud = ToCloud(out.sim.Sweep(k).scan);
    bag.write("/points", cloud.header.stamp, cloud);
  }
  bag.close();
  return out;
}

TEST(PipelineBag, LidarAndImuBagMapsWithTheDefaultConfig) {
  const SimBag b = WriteLidarImuBag(120.0);
  const fs::path out = test::TempDir("fusemap_pipeline_bag", "lidar_imu_out");
  const PipelineConfig config;  // no topic named
  const RunResult r = RunPipeline(config, b.path.string(), out.string());
  EXPECT_EQ(r.dataset_kind, "rosbag");
  EXPECT_EQ(r.scans, b.sim.sweeps.size());
  EXPECT_GT(r.keyframes, 20);
  EXPECT_GT(r.imu_factors, 0);
  EXPECT_GT(r.map_points, 1000u);
  EXPECT_TRUE(HasNote(r, "imu: /imu/data (sensor_msgs/Imu)"));
  EXPECT_TRUE(HasNote(r, "lidar: /points (sensor_msgs/PointCloud2)"));
  EXPECT_TRUE(HasNote(r, "no gnss topic"));
  EXPECT_TRUE(HasNote(r, "T_b_l from /tf_static (imu_link <- velodyne)"));
  EXPECT_TRUE(HasNote(r, "per-point time from field 'time'"));
  EXPECT_TRUE(ReadJson(out / "report.json")["complete"].get<bool>());
  // The key frames against the simulator's truth, both in the levelled start frame: the path's
  // shape (SE(3)-aligned) within 1 % of its length.
  const Trajectory est = ReadTumTrajectory((out / "keyframes.tum").string());
  double worst = 0.0, path = 0.0;
  SE3 T0_true, T0_est;
  bool first = true;
  Eigen::Vector3d prev = Eigen::Vector3d::Zero();
  for (size_t i = 0; i < est.size(); ++i) {
    const int64_t t = est.t_ns[i];
    const auto it = std::lower_bound(b.sim.truth.begin(), b.sim.truth.end(), t,
                                     [](const NavState& s, int64_t x) { return s.t_ns < x; });
    ASSERT_NE(it, b.sim.truth.end());
    const SE3 Tt(it->q, it->p),
        Te(Eigen::Matrix3d(est.T_w_b[i].topLeftCorner<3, 3>()), est.Position(i));
    if (first) {
      T0_true = Tt;
      T0_est = Te;
      first = false;
    } else {
      path += (Tt.p - prev).norm();
    }
    prev = Tt.p;
    const Eigen::Vector3d rel_true = (T0_true.Inverse() * Tt).p;
    const Eigen::Vector3d rel_est = (T0_est.Inverse() * Te).p;
    worst = std::max(worst, (rel_true - rel_est).norm());
  }
  EXPECT_GT(path, 80.0);
  EXPECT_LT(worst, 0.01 * path) << "worst " << worst << " m over " << path << " m";
}

// The same drive with its receiver's fixes: w is ENU at the first good fix and the start heading
// (which the levelled start pose does not know) comes from the fixes with the odometry.
TEST(PipelineBag, LidarImuGnssBagFindsTheHeading) {
  const SimBag b = WriteLidarImuBag(120.0, /*with_fixes=*/true);
  // The drive does not start facing east (the levelled start pose's yaw 0).
  const Eigen::Vector3d x0 = b.sim.truth.front().q * Eigen::Vector3d::UnitX();
  const double yaw0_deg = std::atan2(x0.y(), x0.x()) * 180.0 / M_PI;
  ASSERT_GT(std::abs(yaw0_deg), 30.0) << "the drive must not start facing east";
  const fs::path out = test::TempDir("fusemap_pipeline_bag", "lidar_imu_fix_out");
  const RunResult r = RunPipeline(PipelineConfig{}, b.path.string(), out.string());
  EXPECT_EQ(r.gnss_source, "log");
  EXPECT_GT(r.gnss_factors, 5);
  EXPECT_TRUE(HasNote(r, "world frame: ENU at the first good fix"));
  // Unaligned against the truth, after moving the truth's ENU origin (the start) to the first
  // fix's: within a few fix sigmas.
  const sim::SimGnssFix& first = b.sim.gnss.front();
  const Eigen::Vector3d offset = first.p_w_a_measured;
  const Trajectory est = ReadTumTrajectory((out / "keyframes.tum").string());
  double worst = 0.0;
  for (size_t i = 0; i < est.size(); ++i) {
    const auto it = std::lower_bound(b.sim.truth.begin(), b.sim.truth.end(), est.t_ns[i],
                                     [](const NavState& s, int64_t x) { return s.t_ns < x; });
    ASSERT_NE(it, b.sim.truth.end());
    worst = std::max(worst, ((it->p - offset) - est.Position(i)).head<2>().norm());
  }
  EXPECT_LT(worst, 3.0 * b.sim.config.gnss.sigma_h_m + 1.0) << worst;
}

// ---- the Husky bag --------------------------------------------------------------------------

constexpr const char* kHusky = "rosbag/husky_outdoor_imu_wheel_gps.bag";

nlohmann::json RunHusky(const std::string& name, const PipelineConfig& config) {
  const fs::path out = test::TempDir("fusemap_pipeline_bag", name);
  RunPipeline(config, (test::DataDir() / kHusky).string(), out.string());
  return ReadJson(out / "report.json");
}

// The noise comparisons below were measured with independent fixes (gnss.correlation_time_s 0);
// the GNSS error state, the default since, is compared in husky_gnss_correlation_test.cpp.
PipelineConfig WhiteFixes() {
  PipelineConfig c;
  c.gnss.correlation_time_s = 0.0;
  return c;
}

PipelineConfig StatedNoiseOnly() {
  PipelineConfig c = WhiteFixes();
  c.noise.from_rest = false;
  return c;
}

PipelineConfig FixesUntil60s(bool from_rest, bool imu) {
  PipelineConfig c = WhiteFixes();
  c.noise.from_rest = from_rest;
  c.factors.imu = imu;
  c.gnss.use_until_s = 60.0;
  return c;
}

double Rms(const nlohmann::json& j, const char* which) {
  return j["gnss_fix_distance"][which]["rms_m"].get<double>();
}

// With the bag's stated noise alone (one gyro density for all three axes).
TEST(PipelineBag, HuskyWithTheStatedNoiseFollowsTheFixes) {
  FUSEMAP_REQUIRE_DATA(kHusky);
  const nlohmann::json j = RunHusky("husky_all", StatedNoiseOnly());
  EXPECT_TRUE(j["complete"].get<bool>());
  EXPECT_EQ(j["counts"]["scans"], 0);
  EXPECT_GT(j["counts"]["keyframes"].get<int>(), 300);
  EXPECT_LE(Rms(j, "all_good_fixes"), 2.0);
  EXPECT_EQ(j["gnss_fix_distance"]["all_good_fixes"]["fixes"], 989);
}

// Without noise configuration the per-axis densities of the bag's standstill (noise.from_rest)
// apply.
// After the fixes end at 60 s, IMU + wheel then beat wheel + gyro without the IMU factor, and
// beat IMU + wheel with the stated density on every axis by more than half; with every fix the
// stiffer heading follows the fixes' correlated errors less closely, by at most 0.4 m rms.
TEST(PipelineBag, HuskyStandstillNoiseHelpsOnceTheFixesEnd) {
  FUSEMAP_REQUIRE_DATA(kHusky);
  const nlohmann::json all = RunHusky("husky_rest_all", WhiteFixes());
  const nlohmann::json all_stated = RunHusky("husky_stated_all", StatedNoiseOnly());
  const double imu_wheel = Rms(RunHusky("husky_rest_b", FixesUntil60s(true, true)), "unused_fixes");
  const double gyro_wheel =
      Rms(RunHusky("husky_rest_c", FixesUntil60s(true, false)), "unused_fixes");
  const double stated = Rms(RunHusky("husky_stated_b", FixesUntil60s(false, true)), "unused_fixes");
  EXPECT_LT(imu_wheel, gyro_wheel);
  EXPECT_LT(imu_wheel, 0.5 * stated);
  EXPECT_LT(Rms(all, "all_good_fixes"), Rms(all_stated, "all_good_fixes") + 0.4);
  bool noted = false;
  for (const auto& n : all["notes"])
    noted |= n.get<std::string>().rfind("noise.from_rest:", 0) == 0;
  EXPECT_TRUE(noted);
}

// The bag's own wheel odometry (its integrated pose), turned and shifted onto the fixes of the
// first 60 s by a 2-D rigid least-squares fit: its rms horizontal distance to the later fixes.
double BagWheelOdometryRmsAfter60s() {
  rosbag::Bag bag((test::DataDir() / kHusky).string(), rosbag::bagmode::Read);
  std::vector<std::pair<int64_t, Eigen::Vector2d>> odom, fixes;
  const std::vector<std::string> topics = {"/husky_velocity_controller/odom", "/fix"};
  std::optional<Geodetic> origin;  // ENU at the first fix, as the pipeline's world frame
  for (const rosbag::MessageInstance& m : rosbag::View(bag, rosbag::TopicQuery(topics))) {
    if (const auto o = m.instantiate<nav_msgs::Odometry>()) {
      odom.push_back({static_cast<int64_t>(o->header.stamp.toNSec()),
                      {o->pose.pose.position.x, o->pose.pose.position.y}});
    } else if (const auto f = m.instantiate<sensor_msgs::NavSatFix>()) {
      if (!origin) origin = Geodetic{f->latitude, f->longitude, f->altitude};
      fixes.push_back({static_cast<int64_t>(f->header.stamp.toNSec()),
                       GeodeticToEnu(*origin, {f->latitude, f->longitude, f->altitude}).head<2>()});
    }
  }
  std::sort(odom.begin(), odom.end(),
            [](const auto& a, const auto& b) { return a.first < b.first; });
  std::sort(fixes.begin(), fixes.end(),
            [](const auto& a, const auto& b) { return a.first < b.first; });
  auto at = [&](int64_t t) {
    auto it = std::lower_bound(odom.begin(), odom.end(), t,
                               [](const auto& a, int64_t x) { return a.first < x; });
    if (it == odom.begin()) return it->second;
    if (it == odom.end()) return odom.back().second;
    const double s =
        static_cast<double>(t - (it - 1)->first) / static_cast<double>(it->first - (it - 1)->first);
    return Eigen::Vector2d((1.0 - s) * (it - 1)->second + s * it->second);
  };
  const int64_t t60 = fixes.front().first + SecToNs(60.0);
  Eigen::Vector2d ms = Eigen::Vector2d::Zero(), md = Eigen::Vector2d::Zero();
  std::vector<std::pair<Eigen::Vector2d, Eigen::Vector2d>> pairs;  // odometry, fix
  for (const auto& f : fixes) {
    if (f.first <= t60) pairs.push_back({at(f.first), f.second});
  }
  for (const auto& p : pairs) {
    ms += p.first / static_cast<double>(pairs.size());
    md += p.second / static_cast<double>(pairs.size());
  }
  double c = 0.0, sn = 0.0;
  for (const auto& p : pairs) {
    const Eigen::Vector2d a = p.first - ms, b = p.second - md;
    c += a.dot(b);
    sn += a.x() * b.y() - a.y() * b.x();
  }
  const Eigen::Rotation2Dd R(std::atan2(sn, c));
  double sum = 0.0;
  size_t n = 0;
  for (const auto& f : fixes) {
    if (f.first <= t60) continue;
    sum += (R * (at(f.first) - ms) + md - f.second).squaredNorm();
    ++n;
  }
  return std::sqrt(sum / static_cast<double>(n));
}

// The default configuration (GNSS error state, standstill densities) with the fixes of the first
// 60 s: measured 9.98 m against 19.54 m for the bag's own wheel odometry aligned on the same
// fixes. Tolerance: at most 0.75 of it.
TEST(PipelineBag, HuskyImuAndWheelBeatTheBagsWheelOdometryOnceTheFixesEnd) {
  FUSEMAP_REQUIRE_DATA(kHusky);
  PipelineConfig c;
  c.gnss.use_until_s = 60.0;
  const double imu_wheel = Rms(RunHusky("husky_default_b", c), "unused_fixes");
  const double wheel_odometry = BagWheelOdometryRmsAfter60s();
  std::printf("Husky, fixes of 0-60 s: IMU + wheel %.2f m, the bag's wheel odometry %.2f m\n",
              imu_wheel, wheel_odometry);
  EXPECT_LT(imu_wheel, 0.75 * wheel_odometry);
}

}  // namespace
}  // namespace fusemap::pipeline
