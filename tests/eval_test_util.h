// Helpers of the evaluation tests: a scratch folder, text files, synthetic trajectories.
#pragma once

#include <gtest/gtest.h>
#include <unistd.h>

#include <Eigen/Geometry>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <string>

#include "fusemap/core/so3.h"
#include "fusemap/io/trajectory_io.h"

namespace fusemap::test {

/// A fresh folder under the system temp dir, removed at the end of the test.
class ScratchDir {
 public:
  ScratchDir() {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    path_ = std::filesystem::temp_directory_path() /
            ("fusemap_eval_" + std::string(info->test_suite_name()) + "_" + info->name() + "_" +
             std::to_string(::getpid()));
    std::filesystem::remove_all(path_);
    std::filesystem::create_directories(path_);
  }
  ~ScratchDir() {
    std::error_code ec;
    std::filesystem::remove_all(path_, ec);
  }
  std::string File(const std::string& name) const { return (path_ / name).string(); }
  /// Writes `text` to `name` and returns its path.
  std::string Write(const std::string& name, const std::string& text) const {
    std::ofstream(File(name)) << text;
    return File(name);
  }

 private:
  std::filesystem::path path_;
};

inline Eigen::Matrix4d Pose(const Eigen::Matrix3d& R, const Eigen::Vector3d& p) {
  Eigen::Matrix4d T = Eigen::Matrix4d::Identity();
  T.topLeftCorner<3, 3>() = R;
  T.topRightCorner<3, 1>() = p;
  return T;
}

/// A smooth 3-D path (a wavy loop with turning heading), stamped every dt_ns from t0_ns.
inline Trajectory WavyTrajectory(size_t n, int64_t t0_ns = 1000000000, int64_t dt_ns = 100000000) {
  Trajectory t;
  t.source = "wavy";
  for (size_t i = 0; i < n; ++i) {
    const double s = 0.05 * static_cast<double>(i);
    const Eigen::Vector3d p(10.0 * std::cos(s), 6.0 * std::sin(s), 0.8 * std::sin(3.0 * s));
    const Eigen::Matrix3d R =
        so3::Exp(Eigen::Vector3d(0.1 * std::sin(2.0 * s), 0.05 * std::cos(s), s));
    t.t_ns.push_back(t0_ns + static_cast<int64_t>(i) * dt_ns);
    t.T_w_b.push_back(Pose(R, p));
  }
  return t;
}

}  // namespace fusemap::test
