// The sqlite3 storage files of a ROS 2 bag (internal to the ROS 2 bag reader): their topics
// tables, and their messages tables walked in timestamp order over all files.
//
// Schema (rosbag2's sqlite3 plugin): topics(id, name, type, serialization_format,
// offered_qos_profiles) and messages(id, topic_id, timestamp, data), timestamp in ns.
#pragma once

#include <cstddef>
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "rosbag2_metadata.h"
#include "rosbag2_sqlite.h"

namespace fusemap::rosbag2_detail {

/// A topic of the bag, the same in every storage file.
struct BagTopic {
  std::string name;
  std::string type;
  std::string serialization_format;
  std::string file;  ///< the first storage file that lists it
};

/// One message, valid during the callback only.
struct StoredMessage {
  size_t file = 0;  ///< index into BagStorage::files()
  int64_t id = 0;   ///< messages.id within that file
  int64_t timestamp_ns = 0;
  const std::string* topic = nullptr;
  const uint8_t* data = nullptr;
  size_t size = 0;
};

/// Per-topic message statistics.
struct TopicStats {
  size_t count = 0;
  int64_t t_first_ns = 0;
  int64_t t_last_ns = 0;
};

class BagStorage {
 public:
  /// Opens every storage file of `meta` and reads their topics tables. A topic whose type or
  /// serialization format differs between files, or from metadata.yaml, is an InputError.
  explicit BagStorage(const BagMetadata& meta);

  const std::vector<std::string>& files() const { return files_; }
  /// Every topic by name.
  const std::map<std::string, BagTopic>& topics() const { return topics_; }

  /// Calls `f` for every message of `topic_names` in (timestamp, file, id) order.
  void ForEachMessage(const std::vector<std::string>& topic_names,
                      const std::function<void(const StoredMessage&)>& f) const;

  /// Count and first / last timestamp of every topic (topics without messages included).
  std::map<std::string, TopicStats> Stats() const;

 private:
  void AddTopic(size_t file, int64_t id, BagTopic topic, const BagMetadata& meta);

  std::vector<std::string> files_;
  std::vector<std::unique_ptr<SqliteDb>> dbs_;
  std::map<std::string, BagTopic> topics_;
  std::vector<std::map<int64_t, std::string>> topic_ids_;  // per file: topics.id -> name
};

/// Reads messages.data of message `id` of the storage file at `path` into `data`, and its
/// timestamp; false when the file has no such message.
bool ReadStoredMessage(const std::string& path, int64_t id, std::vector<uint8_t>& data,
                       int64_t* timestamp_ns);

}  // namespace fusemap::rosbag2_detail
