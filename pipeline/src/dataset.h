// Which kind of input a path is, and the one reader of each kind: every form `fusemap run`
// accepts is listed here, and an unrecognized path gets one message naming them all.
#pragma once

#include <string>

#include "fusemap/io/sensor_log.h"
#include "fusemap/pipeline/config.h"

namespace fusemap::pipeline {

enum class DatasetKind { kKittiRaw, kKittiOdometry, kScanFolder, kRosbag1, kRosbag2 };

/// "kitti_raw", "kitti_odometry", "scan_folder", "rosbag", "rosbag2" (report.json's dataset_kind).
const char* DatasetKindName(DatasetKind kind);

/// The forms of input fusemap reads, in one line, for error messages and --help.
const char* AcceptedInputForms();

/// The kind of input at `path`, found from its layout alone (no file is parsed). Throws
/// InputError naming the path and listing AcceptedInputForms() when it is none of them.
DatasetKind DetectDatasetKind(const std::string& path);

/// Reads the input at `path` with the reader of its kind.
SensorLog ReadDataset(const PipelineConfig& config, const std::string& path, DatasetKind kind);

}  // namespace fusemap::pipeline
