#include "dataset.h"

#include <filesystem>
#include <system_error>

#include "fusemap/core/error.h"
#include "fusemap/io/kitti_raw.h"
#include "fusemap/io/kitti_sequence.h"
#include "fusemap/io/rosbag2_reader.h"
#include "fusemap/io/rosbag_reader.h"
#include "fusemap/io/scan_folder.h"

namespace fusemap::pipeline {
namespace {

namespace fs = std::filesystem;

bool IsDir(const fs::path& p) {
  std::error_code ec;
  return fs::is_directory(p, ec);
}
bool IsFile(const fs::path& p) {
  std::error_code ec;
  return fs::is_regular_file(p, ec);
}

// A file a scan folder may hold.
bool IsScanFile(const fs::path& p) {
  const std::string ext = p.extension().string();
  return ext == ".pcd" || ext == ".ply" || ext == ".bin";
}

bool HoldsScanFiles(const fs::path& dir) {
  std::error_code ec;
  for (fs::directory_iterator it(dir, ec), end; !ec && it != end; it.increment(ec)) {
    if (IsScanFile(it->path()) && IsFile(it->path())) return true;
  }
  return false;
}

bool HoldsDb3Files(const fs::path& dir) {
  std::error_code ec;
  for (fs::directory_iterator it(dir, ec), end; !ec && it != end; it.increment(ec)) {
    if (it->path().extension() == ".db3" && IsFile(it->path())) return true;
  }
  return false;
}

}  // namespace

const char* DatasetKindName(DatasetKind kind) {
  switch (kind) {
    case DatasetKind::kKittiRaw:
      return "kitti_raw";
    case DatasetKind::kKittiOdometry:
      return "kitti_odometry";
    case DatasetKind::kScanFolder:
      return "scan_folder";
    case DatasetKind::kRosbag1:
      return "rosbag";
    case DatasetKind::kRosbag2:
      return "rosbag2";
  }
  return "unknown";
}

const char* AcceptedInputForms() {
  return "a KITTI raw drive folder (oxts/, velodyne_points/); a KITTI odometry sequence folder "
         "(velodyne/, times.txt, calib.txt); a folder of scans (.pcd, .ply or KITTI .bin, directly "
         "or in Scans/, scans/ or velodyne/, stamped by times.txt or numeric file names); a ROS 1 "
         "bag (.bag); a ROS 2 bag folder (metadata.yaml and .db3)";
}

DatasetKind DetectDatasetKind(const std::string& path) {
  const fs::path p(path);
  std::error_code ec;
  if (!fs::exists(p, ec)) throw InputError(path, 0, "no such dataset");
  if (IsDir(p)) {
    if (IsDir(p / "oxts")) return DatasetKind::kKittiRaw;
    if (IsFile(p / "metadata.yaml")) return DatasetKind::kRosbag2;
    if (IsDir(p / "velodyne") && IsFile(p / "times.txt") && IsFile(p / "calib.txt")) {
      return DatasetKind::kKittiOdometry;
    }
    for (const char* sub : {"Scans", "scans", "velodyne"}) {
      if (IsDir(p / sub) && HoldsScanFiles(p / sub)) return DatasetKind::kScanFolder;
    }
    if (HoldsScanFiles(p)) return DatasetKind::kScanFolder;
    // .db3 files without metadata.yaml: the ROS 2 reader says what is missing.
    if (HoldsDb3Files(p)) return DatasetKind::kRosbag2;
  } else if (IsFile(p) && p.extension() == ".bag") {
    return DatasetKind::kRosbag1;
  }
  throw InputError(path, 0,
                   std::string("not an input fusemap reads; it reads ") + AcceptedInputForms());
}

SensorLog ReadDataset(const PipelineConfig& config, const std::string& path, DatasetKind kind) {
  switch (kind) {
    case DatasetKind::kKittiRaw:
      return ReadKittiRaw(path);
    case DatasetKind::kRosbag1: {
      RosbagOptions opt;
      opt.topics.imu = config.input.topic_imu;
      opt.topics.lidar = config.input.topic_lidar;
      opt.topics.gnss = config.input.topic_gnss;
      opt.topics.wheel = config.input.topic_wheel;
      opt.select_by_type = true;  // empty names: the bag's one topic of each sensor's type
      return ReadRosbag(path, opt);
    }
    case DatasetKind::kRosbag2: {
      RosbagOptions opt;
      opt.topics.imu = config.input.topic_imu;
      opt.topics.lidar = config.input.topic_lidar;
      opt.topics.gnss = config.input.topic_gnss;
      opt.topics.wheel = config.input.topic_wheel;
      opt.select_by_type = true;
      return ReadRosbag2(path, opt);
    }
    case DatasetKind::kKittiOdometry:
      return ReadKittiOdometrySequence(path);
    case DatasetKind::kScanFolder:
      return ReadScanFolder(path);
  }
  throw InputError(path, 0, std::string("unknown input kind ") + DatasetKindName(kind));
}

}  // namespace fusemap::pipeline
