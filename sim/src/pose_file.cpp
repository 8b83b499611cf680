#include "fusemap/sim/pose_file.h"

#include <cmath>
#include <filesystem>

#include "fusemap/core/error.h"
#include "fusemap/io/kitti_odometry.h"
#include "fusemap/io/kitti_oxts.h"
#include "fusemap/io/trajectory_io.h"
#include "fusemap/sim/simulate.h"

namespace fusemap::sim {
namespace {

namespace fs = std::filesystem;

// kitti-poses: the odometry ground truth carried into the simulated IMU frame by io's reader,
// with times.txt and calib.txt of the sequence unless given.
std::vector<StampedPose> ReadKittiPoseFile(const FileTrajectoryConfig& c, const SE3& T_b_l) {
  const fs::path poses(c.file);
  const fs::path seq = poses.parent_path().parent_path() / "sequences" / poses.stem();
  const std::string times = c.times.empty() ? (seq / "times.txt").string() : c.times;
  const std::string calib = c.calib.empty() ? (seq / "calib.txt").string() : c.calib;
  return ReadKittiOdometryGroundTruth(c.file, times, calib, T_b_l.Inverse());
}

// oxts: a KITTI oxts/ folder or a drive folder holding one, ENU at the first packet.
std::vector<StampedPose> ReadOxtsPoses(const std::string& path) {
  fs::path dir(path);
  if (fs::exists(dir / "oxts")) dir /= "oxts";
  return OxtsPosesEnu(ReadOxts(dir.string()));
}

std::vector<StampedPose> ReadPoses(const FileTrajectoryConfig& c, const SE3& T_b_l) {
  if (c.format == "tum") return StampedPosesFromTrajectory(ReadTumTrajectory(c.file));
  if (c.format == "kitti-poses") return ReadKittiPoseFile(c, T_b_l);
  if (c.format == "oxts") return ReadOxtsPoses(c.file);
  throw ConfigError("trajectory.format",
                    "must be tum, kitti-poses or oxts, got '" + c.format + "'");
}

}  // namespace

std::vector<MotionSample> ReadTrajectoryFile(const FileTrajectoryConfig& c, const SE3& T_b_l) {
  const std::vector<StampedPose> poses = ReadPoses(c, T_b_l);
  if (poses.size() < 4) {
    throw InputError(c.file, 0, "needs at least 4 poses, got " + std::to_string(poses.size()));
  }
  std::vector<MotionSample> out;
  const int64_t t0_ns = poses.front().t_ns;
  const Eigen::Vector3d p0 = poses.front().p;
  for (size_t k = 0; k < poses.size(); ++k) {
    const StampedPose& s = poses[k];
    const double t = 1e-9 * static_cast<double>(s.t_ns - t0_ns);
    if (k > 0 && !(s.t_ns > poses[k - 1].t_ns)) {
      // The readers refuse stamps that go back; a repeated one would make the spline singular.
      throw InputError(c.file, 0,
                       "pose " + std::to_string(k + 1) + " repeats the stamp of the pose before (" +
                           std::to_string(t) + " s)");
    }
    if (c.max_duration_s > 0.0 && t > c.max_duration_s) break;
    MotionSample m;
    m.t = t;
    m.p = s.p - p0;
    const Eigen::Vector3d rpy = RpyFromQuat(s.q);
    m.roll = rpy.x();
    m.pitch = rpy.y();
    m.yaw = rpy.z();
    if (!out.empty()) {
      while (m.yaw - out.back().yaw > M_PI) m.yaw -= 2.0 * M_PI;
      while (m.yaw - out.back().yaw < -M_PI) m.yaw += 2.0 * M_PI;
    }
    out.push_back(m);
  }
  if (out.size() < 4) throw InputError(c.file, 0, "fewer than 4 poses within max_duration_s");
  return out;
}

}  // namespace fusemap::sim
