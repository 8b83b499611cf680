// What every reader (KITTI raw, ROS bag, simulator output) produces: the small sensor samples in
// memory, the lidar scans by reference (loaded on demand, so a long drive is never held whole),
// the extrinsics, optional ground truth, and the merged time-ordered event stream.
#pragma once

#include <cstddef>
#include <cstdint>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "fusemap/core/se3.h"
#include "fusemap/core/types.h"
#include "fusemap/io/geodetic.h"

namespace fusemap {

/// Sensor extrinsics of the body (IMU) frame b.
struct Extrinsics {
  SE3 T_b_l;                                        ///< lidar -> body
  SE3 T_b_o;                                        ///< wheel-odometry frame -> body
  Eigen::Vector3d p_b_a = Eigen::Vector3d::Zero();  ///< GNSS antenna position in body
};

/// Where one lidar scan is and when it was taken (the points stay on disk until loaded).
struct ScanInfo {
  int64_t t_ns = 0;        ///< reference stamp
  int64_t t_start_ns = 0;  ///< sweep start (== t_ns when unknown)
  int64_t t_end_ns = 0;    ///< sweep end (== t_ns when unknown)
  std::string path;        ///< file, or the container (bag) it lives in
  size_t index = 0;        ///< position within the log
};

/// Loads scan `index` of a log. Implementations throw InputError naming the file on bad data.
class ScanLoader {
 public:
  virtual ~ScanLoader() = default;
  virtual LidarScan Load(const ScanInfo& info) const = 0;
};

enum class SensorKind { kImu, kGnss, kWheel, kLidar };

/// One entry of the merged stream: which sensor, when, and its index in that sensor's vector.
struct SensorEvent {
  SensorKind kind = SensorKind::kImu;
  int64_t t_ns = 0;
  size_t index = 0;
};

struct SensorLog {
  std::string source;  ///< the dataset path it was read from
  std::vector<ImuSample> imu;
  std::vector<GnssFix> gnss;
  std::vector<WheelSpeed> wheel;
  std::vector<ScanInfo> scans;
  std::vector<StampedPose> ground_truth;  ///< T_w_b in the body frame; empty when unknown
  /// The geodetic origin of the world frame w of `ground_truth` when w is local ENU there.
  std::optional<Geodetic> world_origin;
  /// True when `gnss` comes from a receiver independent of the ground truth (a simulator's
  /// gnss/ folder, a bag's NavSatFix); false when the fixes are the solution the ground truth
  /// itself is (KITTI's OXTS packets), so evaluating against them would be circular.
  bool gnss_independent = false;
  Extrinsics extrinsics;
  std::shared_ptr<const ScanLoader> loader;  ///< null when the log has no scans
  /// Scans the reader left out of `scans`, by reason (e.g. "missing_file": a stamp without its
  /// file), and what it has to say about them; the run reports both.
  std::map<std::string, size_t> skipped_scans_by_reason;
  std::vector<std::string> notes;

  /// All events merged by time (ties broken by SensorKind order, then index). Each sensor's own
  /// vector must already be in non-decreasing time order (the readers check it).
  std::vector<SensorEvent> Events() const;
  LidarScan LoadScan(size_t i) const;
};

}  // namespace fusemap
