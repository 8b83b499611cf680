// KITTI pose files (io/src/trajectory_io.cpp): format detection and ReadKittiTrajectory.
#include "fusemap/io/trajectory_io.h"
#include "fuzz_support.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace fusemap;
  const std::string path = fuzz::TempInput(data, size, "poses.txt");
  fuzz::TypedErrorOrResult([&] { DetectTrajectoryFormat(path); });
  Trajectory traj;
  if (!fuzz::TypedErrorOrResult([&] { traj = ReadKittiTrajectory(path); })) return 0;
  fuzz::Require(!traj.empty() && !traj.stamped(), "accepted KITTI file without unstamped poses");
  for (const Eigen::Matrix4d& T : traj.T_w_b) {
    fuzz::RequireFinite(T, "pose");
    const Eigen::Matrix3d R = T.topLeftCorner<3, 3>();
    fuzz::Require((R.transpose() * R - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff() <= 1e-2,
                  "accepted KITTI 3x3 part is not a rotation to 1e-2");
  }
  return 0;
}
