// metadata.yaml of a ROS 2 bag folder (internal to the ROS 2 bag reader): the storage plugin,
// the storage files and the topics, as `ros2 bag record` writes them at the end of a recording.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace fusemap::rosbag2_detail {

struct TopicMetadata {
  std::string name;
  std::string type;                  ///< e.g. sensor_msgs/msg/Imu
  std::string serialization_format;  ///< cdr
  uint64_t message_count = 0;
};

struct BagMetadata {
  std::string folder;
  std::string metadata_path;  ///< folder/metadata.yaml
  int version = 0;
  std::string storage_identifier;  ///< sqlite3 (the only storage read here)
  std::vector<std::string> files;  ///< folder / relative_file_paths, each an existing file
  std::vector<TopicMetadata> topics;
  int64_t starting_time_ns = 0;
  int64_t duration_ns = 0;
  uint64_t message_count = 0;
};

/// The folder of a ROS 2 bag given as the folder itself, its metadata.yaml or one of its .db3
/// files.
std::string BagFolderOf(const std::string& path);

/// Reads and checks the metadata of the bag at `path` (see BagFolderOf). Throws InputError
/// naming metadata.yaml: missing (the message says so, and which .db3 files the folder holds),
/// not valid YAML, a required key absent or of the wrong type, a storage other than sqlite3, a
/// compressed bag, or a listed storage file that does not exist.
BagMetadata ReadBagMetadata(const std::string& path);

}  // namespace fusemap::rosbag2_detail
