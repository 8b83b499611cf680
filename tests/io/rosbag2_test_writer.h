// Writes ROS 2 bags for the tests and the streaming benchmark: a CDR serializer of the messages
// the reader decodes (taking the ROS 1 message structs, so one message can go into a ROS 1 and a
// ROS 2 bag alike), and a rosbag2 folder writer (sqlite3 storage files + metadata.yaml).
#pragma once

#include <geometry_msgs/TwistStamped.h>
#include <geometry_msgs/TwistWithCovarianceStamped.h>
#include <nav_msgs/Odometry.h>
#include <sensor_msgs/Imu.h>
#include <sensor_msgs/NavSatFix.h>
#include <sensor_msgs/PointCloud2.h>
#include <sqlite3.h>

#include <algorithm>
#include <array>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <stdexcept>
#include <string>
#include <vector>

namespace fusemap::test {

/// Plain CDR (XCDR1): the encapsulation header, then primitives aligned to their size.
class CdrWriter {
 public:
  explicit CdrWriter(bool big_endian = false) : big_endian_(big_endian) {
    bytes_ = {0x00, static_cast<uint8_t>(big_endian ? 0x00 : 0x01), 0x00, 0x00};
  }
  void U8(uint8_t v) { Put(v, 1); }
  void U16(uint16_t v) { Put(v, 2); }
  void U32(uint32_t v) { Put(v, 4); }
  void I32(int32_t v) { Put(static_cast<uint32_t>(v), 4); }
  void F64(double v) {
    uint64_t bits;
    std::memcpy(&bits, &v, 8);
    Put(bits, 8);
  }
  template <typename Array>
  void F64s(const Array& a) {
    for (double v : a) F64(v);
  }
  void String(const std::string& s) {
    U32(static_cast<uint32_t>(s.size() + 1));
    bytes_.insert(bytes_.end(), s.begin(), s.end());
    bytes_.push_back(0);
  }
  void Raw(const uint8_t* p, size_t n) { bytes_.insert(bytes_.end(), p, p + n); }
  const std::vector<uint8_t>& bytes() const { return bytes_; }

 private:
  void Put(uint64_t v, size_t n) {
    while ((bytes_.size() - 4) % n != 0) bytes_.push_back(0);
    for (size_t i = 0; i < n; ++i) {
      const size_t shift = big_endian_ ? 8 * (n - 1 - i) : 8 * i;
      bytes_.push_back(static_cast<uint8_t>(v >> shift));
    }
  }
  bool big_endian_;
  std::vector<uint8_t> bytes_;
};

inline void CdrHeader(CdrWriter& w, const std_msgs::Header& h) {
  w.I32(static_cast<int32_t>(h.stamp.sec));
  w.U32(h.stamp.nsec);
  w.String(h.frame_id);
}
inline void CdrVector3(CdrWriter& w, const geometry_msgs::Vector3& v) {
  w.F64(v.x);
  w.F64(v.y);
  w.F64(v.z);
}
inline void CdrTwist(CdrWriter& w, const geometry_msgs::Twist& t) {
  CdrVector3(w, t.linear);
  CdrVector3(w, t.angular);
}

inline std::vector<uint8_t> ToCdr(const sensor_msgs::Imu& m, bool big_endian = false) {
  CdrWriter w(big_endian);
  CdrHeader(w, m.header);
  w.F64s(std::array<double, 4>{m.orientation.x, m.orientation.y, m.orientation.z, m.orientation.w});
  w.F64s(m.orientation_covariance);
  CdrVector3(w, m.angular_velocity);
  w.F64s(m.angular_velocity_covariance);
  CdrVector3(w, m.linear_acceleration);
  w.F64s(m.linear_acceleration_covariance);
  return w.bytes();
}

inline std::vector<uint8_t> ToCdr(const nav_msgs::Odometry& m, bool big_endian = false) {
  CdrWriter w(big_endian);
  CdrHeader(w, m.header);
  w.String(m.child_frame_id);
  const geometry_msgs::Pose& p = m.pose.pose;
  w.F64s(std::array<double, 7>{p.position.x, p.position.y, p.position.z, p.orientation.x,
                               p.orientation.y, p.orientation.z, p.orientation.w});
  w.F64s(m.pose.covariance);
  CdrTwist(w, m.twist.twist);
  w.F64s(m.twist.covariance);
  return w.bytes();
}

inline std::vector<uint8_t> ToCdr(const geometry_msgs::TwistStamped& m, bool big_endian = false) {
  CdrWriter w(big_endian);
  CdrHeader(w, m.header);
  CdrTwist(w, m.twist);
  return w.bytes();
}

inline std::vector<uint8_t> ToCdr(const geometry_msgs::TwistWithCovarianceStamped& m,
                                  bool big_endian = false) {
  CdrWriter w(big_endian);
  CdrHeader(w, m.header);
  CdrTwist(w, m.twist.twist);
  w.F64s(m.twist.covariance);
  return w.bytes();
}

inline std::vector<uint8_t> ToCdr(const sensor_msgs::NavSatFix& m, bool big_endian = false) {
  CdrWriter w(big_endian);
  CdrHeader(w, m.header);
  w.U8(static_cast<uint8_t>(m.status.status));
  w.U16(m.status.service);
  w.F64(m.latitude);
  w.F64(m.longitude);
  w.F64(m.altitude);
  w.F64s(m.position_covariance);
  w.U8(m.position_covariance_type);
  return w.bytes();
}

inline std::vector<uint8_t> ToCdr(const sensor_msgs::PointCloud2& m, bool big_endian = false) {
  CdrWriter w(big_endian);
  CdrHeader(w, m.header);
  w.U32(m.height);
  w.U32(m.width);
  w.U32(static_cast<uint32_t>(m.fields.size()));
  for (const sensor_msgs::PointField& f : m.fields) {
    w.String(f.name);
    w.U32(f.offset);
    w.U8(f.datatype);
    w.U32(f.count);
  }
  w.U8(m.is_bigendian);
  w.U32(m.point_step);
  w.U32(m.row_step);
  w.U32(static_cast<uint32_t>(m.data.size()));
  w.Raw(m.data.data(), m.data.size());
  w.U8(m.is_dense);
  return w.bytes();
}

/// A rosbag2 folder with sqlite3 storage: bag_0.db3, bag_1.db3 after NextFile(), ...; Close()
/// (or the destructor) writes metadata.yaml.
class Rosbag2Writer {
 public:
  explicit Rosbag2Writer(std::filesystem::path folder) : folder_(std::move(folder)) {
    std::filesystem::remove_all(folder_);
    std::filesystem::create_directories(folder_);
    NextFile();
  }
  ~Rosbag2Writer() { Close(); }

  /// Starts the next storage file (its topics table starts empty, as rosbag2's does).
  void NextFile() {
    CloseDb();
    files_.push_back("bag_" + std::to_string(files_.size()) + ".db3");
    if (sqlite3_open((folder_ / files_.back()).c_str(), &db_) != SQLITE_OK) Fail("open");
    // As rosbag2's default write preset: no fsync, journal in memory.
    Exec("PRAGMA synchronous = OFF; PRAGMA journal_mode = MEMORY;");
    Exec(
        "CREATE TABLE schema(schema_version INTEGER PRIMARY KEY, ros_distro TEXT NOT NULL);"
        "INSERT INTO schema VALUES (3, 'humble');"
        "CREATE TABLE topics(id INTEGER PRIMARY KEY, name TEXT NOT NULL, type TEXT NOT NULL,"
        " serialization_format TEXT NOT NULL, offered_qos_profiles TEXT NOT NULL);"
        "CREATE TABLE messages(id INTEGER PRIMARY KEY, topic_id INTEGER NOT NULL,"
        " timestamp INTEGER NOT NULL, data BLOB NOT NULL);"
        "CREATE INDEX timestamp_idx ON messages (timestamp ASC);"
        "BEGIN;");
    if (sqlite3_prepare_v2(db_, "INSERT INTO messages(topic_id, timestamp, data) VALUES (?, ?, ?)",
                           -1, &insert_, nullptr) != SQLITE_OK) {
      Fail("prepare");
    }
    file_ids_.clear();
  }

  void Write(const std::string& topic, const std::string& type, int64_t t_ns,
             const std::vector<uint8_t>& data, const std::string& format = "cdr") {
    auto& meta = topics_[topic];
    if (meta.type.empty()) meta = {type, format, 0};
    if (!file_ids_.count(topic)) {
      const int64_t id = static_cast<int64_t>(file_ids_.size()) + 1;
      file_ids_[topic] = id;
      Exec("INSERT INTO topics VALUES (" + std::to_string(id) + ", '" + topic + "', '" + type +
           "', '" + format + "', '');");
    }
    sqlite3_bind_int64(insert_, 1, file_ids_[topic]);
    sqlite3_bind_int64(insert_, 2, t_ns);
    sqlite3_bind_blob(insert_, 3, data.data(), static_cast<int>(data.size()), SQLITE_TRANSIENT);
    if (sqlite3_step(insert_) != SQLITE_DONE) Fail("insert");
    sqlite3_reset(insert_);
    ++meta.count;
    t_min_ = std::min(t_min_, t_ns);
    t_max_ = std::max(t_max_, t_ns);
  }

  void Close() {
    if (closed_) return;
    closed_ = true;
    CloseDb();
    size_t total = 0;
    std::ofstream y(folder_ / "metadata.yaml");
    const int64_t start = total_empty() ? 0 : t_min_,
                  duration = total_empty() ? 0 : t_max_ - t_min_;
    y << "rosbag2_bagfile_information:\n  version: 5\n  storage_identifier: sqlite3\n"
      << "  duration:\n    nanoseconds: " << duration << "\n"
      << "  starting_time:\n    nanoseconds_since_epoch: " << start << "\n";
    for (const auto& [name, t] : topics_) total += t.count;
    y << "  message_count: " << total << "\n  topics_with_message_count:\n";
    for (const auto& [name, t] : topics_) {
      y << "    - topic_metadata:\n        name: " << name << "\n        type: " << t.type
        << "\n        serialization_format: " << t.format
        << "\n        offered_qos_profiles: \"\"\n      message_count: " << t.count << "\n";
    }
    y << "  compression_format: \"\"\n  compression_mode: \"\"\n  relative_file_paths:\n";
    for (const std::string& f : files_) y << "    - " << f << "\n";
  }

 private:
  struct Topic {
    std::string type, format;
    size_t count = 0;
  };
  bool total_empty() const { return t_min_ > t_max_; }
  void Exec(const std::string& sql) {
    if (sqlite3_exec(db_, sql.c_str(), nullptr, nullptr, nullptr) != SQLITE_OK) Fail(sql);
  }
  void CloseDb() {
    if (!db_) return;
    sqlite3_finalize(insert_);
    insert_ = nullptr;
    Exec("COMMIT;");
    sqlite3_close(db_);
    db_ = nullptr;
  }
  [[noreturn]] void Fail(const std::string& what) {
    throw std::runtime_error("Rosbag2Writer: " + what + ": " + (db_ ? sqlite3_errmsg(db_) : ""));
  }

  std::filesystem::path folder_;
  std::vector<std::string> files_;
  std::map<std::string, Topic> topics_;
  std::map<std::string, int64_t> file_ids_;
  sqlite3* db_ = nullptr;
  sqlite3_stmt* insert_ = nullptr;
  int64_t t_min_ = INT64_MAX, t_max_ = INT64_MIN;
  bool closed_ = false;
};

}  // namespace fusemap::test
