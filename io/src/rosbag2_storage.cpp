#include "rosbag2_storage.h"

#include <algorithm>
#include <cstring>

#include "fusemap/core/error.h"

namespace fusemap::rosbag2_detail {
namespace {

struct Cursor {
  size_t file = 0;
  std::unique_ptr<SqliteStatement> stmt;
  bool has_row = false;
};

// "ORDER BY timestamp, id" over the messages of the given topic ids.
std::string MessagesQuery(const std::vector<int64_t>& ids) {
  std::string in;
  for (int64_t id : ids) in += (in.empty() ? "" : ",") + std::to_string(id);
  return "SELECT id, topic_id, timestamp, data FROM messages WHERE topic_id IN (" + in +
         ") ORDER BY timestamp, id";
}

}  // namespace

BagStorage::BagStorage(const BagMetadata& meta) : files_(meta.files) {
  for (size_t k = 0; k < files_.size(); ++k) {
    dbs_.push_back(std::make_unique<SqliteDb>(files_[k]));
    topic_ids_.emplace_back();
    SqliteStatement q(*dbs_[k], "SELECT id, name, type, serialization_format FROM topics",
                      "not a ROS 2 bag storage file (reading its topics table)");
    while (q.Step()) {
      AddTopic(k, q.Int64(0), {q.Text(1), q.Text(2), q.Text(3), files_[k]}, meta);
    }
  }
}

void BagStorage::AddTopic(size_t file, int64_t id, BagTopic topic, const BagMetadata& meta) {
  auto differs = [&](const std::string& where, const BagTopic& other) {
    if (other.type == topic.type && other.serialization_format == topic.serialization_format) {
      return;
    }
    throw InputError(files_[file], 0,
                     "topic " + topic.name + " is " + topic.type + " (" +
                         topic.serialization_format + ") here but " + other.type + " (" +
                         other.serialization_format + ") in " + where);
  };
  for (const TopicMetadata& t : meta.topics) {
    if (t.name == topic.name)
      differs(meta.metadata_path, {t.name, t.type, t.serialization_format, ""});
  }
  const auto it = topics_.find(topic.name);
  if (it != topics_.end()) {
    differs(it->second.file, it->second);
  } else {
    topics_.emplace(topic.name, topic);
  }
  topic_ids_[file][id] = topic.name;
}

void BagStorage::ForEachMessage(const std::vector<std::string>& topic_names,
                                const std::function<void(const StoredMessage&)>& f) const {
  std::vector<Cursor> cursors;
  for (size_t k = 0; k < files_.size(); ++k) {
    std::vector<int64_t> ids;
    for (const auto& [id, name] : topic_ids_[k]) {
      if (std::find(topic_names.begin(), topic_names.end(), name) != topic_names.end()) {
        ids.push_back(id);
      }
    }
    if (ids.empty()) continue;
    Cursor c;
    c.file = k;
    c.stmt = std::make_unique<SqliteStatement>(*dbs_[k], MessagesQuery(ids),
                                               "cannot read the messages table");
    c.has_row = c.stmt->Step();
    cursors.push_back(std::move(c));
  }
  for (;;) {
    Cursor* next = nullptr;
    for (Cursor& c : cursors) {
      if (c.has_row && (!next || c.stmt->Int64(2) < next->stmt->Int64(2))) next = &c;
    }
    if (!next) return;
    StoredMessage m;
    m.file = next->file;
    m.id = next->stmt->Int64(0);
    m.timestamp_ns = next->stmt->Int64(2);
    m.topic = &topic_ids_[next->file].at(next->stmt->Int64(1));
    m.data = next->stmt->Blob(3, &m.size);
    f(m);
    next->has_row = next->stmt->Step();
  }
}

std::map<std::string, TopicStats> BagStorage::Stats() const {
  std::map<std::string, TopicStats> out;
  for (const auto& [name, topic] : topics_) out[name];
  for (size_t k = 0; k < files_.size(); ++k) {
    SqliteStatement q(*dbs_[k],
                      "SELECT topic_id, COUNT(*), MIN(timestamp), MAX(timestamp) FROM messages "
                      "GROUP BY topic_id",
                      "cannot read the messages table");
    while (q.Step()) {
      const auto name = topic_ids_[k].find(q.Int64(0));
      if (name == topic_ids_[k].end()) {
        throw InputError(files_[k], 0,
                         "messages of topic id " + std::to_string(q.Int64(0)) +
                             ", which the topics table does not list");
      }
      TopicStats& s = out[name->second];
      const int64_t first = q.Int64(2), last = q.Int64(3);
      s.t_first_ns = s.count == 0 ? first : std::min(s.t_first_ns, first);
      s.t_last_ns = s.count == 0 ? last : std::max(s.t_last_ns, last);
      s.count += static_cast<size_t>(q.Int64(1));
    }
  }
  return out;
}

bool ReadStoredMessage(const std::string& path, int64_t id, std::vector<uint8_t>& data,
                       int64_t* timestamp_ns) {
  const SqliteDb db(path);
  SqliteStatement q(db, "SELECT timestamp, data FROM messages WHERE id = ?1",
                    "cannot read the messages table");
  q.BindInt64(1, id);
  if (!q.Step()) return false;
  *timestamp_ns = q.Int64(0);
  size_t size = 0;
  const uint8_t* p = q.Blob(1, &size);
  data.resize(size);
  if (size > 0) std::memcpy(data.data(), p, size);
  return true;
}

}  // namespace fusemap::rosbag2_detail
