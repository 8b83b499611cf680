// TUM trajectories (io/src/trajectory_io.cpp): ReadTumTrajectory on a file holding the bytes.
#include "fusemap/io/trajectory_io.h"
#include "fuzz_support.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace fusemap;
  const std::string path = fuzz::TempInput(data, size, "trajectory.tum");
  Trajectory traj;
  if (!fuzz::TypedErrorOrResult([&] { traj = ReadTumTrajectory(path); })) return 0;
  fuzz::Require(!traj.empty() && traj.stamped(), "accepted TUM file without stamped poses");
  for (size_t i = 0; i < traj.size(); ++i) {
    fuzz::RequireFinite(traj.T_w_b[i], "pose");
    const Eigen::Matrix3d R = traj.T_w_b[i].topLeftCorner<3, 3>();
    fuzz::Require((R.transpose() * R - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff() < 1e-6,
                  "TUM rotation is not orthonormal");
    fuzz::Require(i == 0 || traj.t_ns[i] >= traj.t_ns[i - 1], "TUM stamps decrease");
  }
  return 0;
}
