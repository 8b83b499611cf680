// Trajectory files: TUM (`t x y z qx qy qz qw`, one stamped pose a line) and KITTI odometry (a
// row-major 3x4 [R | p] a line, no stamps). Poses are kept as the 4x4 matrices the file describes
// (a KITTI rotation is not re-orthonormalized), so that evaluation sees exactly what was written.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <vector>

#include "fusemap/core/trajectory.h"
#include "fusemap/core/types.h"

namespace fusemap {

enum class TrajectoryFormat { kTum, kKitti };

/// "tum" / "kitti" (the names the CLI and configuration use).
const char* TrajectoryFormatName(TrajectoryFormat format);
/// Inverse of TrajectoryFormatName; throws ConfigError(field, ...) on any other name.
TrajectoryFormat TrajectoryFormatFromName(const std::string& name, const std::string& field);

/// Reads a TUM file. Blank lines and lines starting with '#' are skipped; every other line must
/// hold 8 finite numbers (separated by blanks or commas) with positions within +-1e9 m and a
/// quaternion of unit norm to within kUnitQuaternionTolerance (core/unit_quaternion.h), which is
/// normalized. Throws InputError(file, line, reason) on a bad line, on a stamp smaller than the
/// previous one, on a missing file and on a file without poses. Repeated stamps are kept (the
/// TUM fr2/desk ground truth has one; association then takes the first of them, as evo does).
Trajectory ReadTumTrajectory(const std::string& path);

/// Reads a KITTI pose file: 12 finite numbers a line (positions within +-1e9 m), whose 3x3 part
/// must be a rotation to 1e-2
/// (catches transposed or foreign files; the values themselves are kept as written).
Trajectory ReadKittiTrajectory(const std::string& path);

/// The format of a file from its first pose line: 8 values -> TUM, 12 -> KITTI.
TrajectoryFormat DetectTrajectoryFormat(const std::string& path);

Trajectory ReadTrajectory(const std::string& path, TrajectoryFormat format);

/// Writes TUM lines (stamp in seconds with 9 decimals, values with 17 significant digits, unit
/// quaternion from the rotation part). Needs a stamped trajectory. Throws InputError when the file
/// cannot be written.
void WriteTumTrajectory(const std::string& path, const Trajectory& trajectory);
/// Writes KITTI 3x4 rows with 17 significant digits (stamps, if any, are not written).
void WriteKittiTrajectory(const std::string& path, const Trajectory& trajectory);
void WriteTrajectory(const std::string& path, const Trajectory& trajectory,
                     TrajectoryFormat format);

/// Between fusemap's StampedPose vectors and trajectories.
Trajectory TrajectoryFromStampedPoses(const std::vector<StampedPose>& poses,
                                      const std::string& source = "");
std::vector<StampedPose> StampedPosesFromTrajectory(const Trajectory& trajectory);

}  // namespace fusemap
