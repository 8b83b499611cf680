#include "fusemap/io/rosbag2_reader.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <map>
#include <sstream>

#include "fusemap/core/error.h"
#include "fusemap/io/topic_select.h"
#include "rosbag2_messages.h"
#include "rosbag2_metadata.h"
#include "rosbag2_storage.h"
#include "rosbag_pointcloud.h"

namespace fusemap {
namespace {

namespace fs = std::filesystem;
using namespace rosbag2_detail;  // NOLINT: the internal pieces of this one reader

constexpr const char* kCdr = "cdr";

std::string ListTopics(const std::map<std::string, BagTopic>& topics) {
  if (topics.empty()) return "the bag has no topics";
  std::ostringstream os;
  os << "the bag has:";
  for (const auto& [name, topic] : topics) os << " " << name << " (" << topic.type << ")";
  return os.str();
}

std::string Where(const std::string& topic, size_t n) {
  return "topic " + topic + ", message " + std::to_string(n);
}

// The configured topics (each must exist, be of a type its reader decodes, and be CDR), as in
// ReadRosbag.
std::vector<std::string> SelectTopics(const std::string& path, const BagStorage& storage,
                                      const RosbagTopics& t) {
  const std::vector<std::pair<std::string, std::vector<std::string>>> wanted = {
      {t.imu, {kImuType}},
      {t.wheel, {kOdometryType, kTwistType, kTwistCovType}},
      {t.gnss, {kFixType}},
      {t.lidar, {kCloudType}}};
  std::vector<std::string> topics;
  for (const auto& [topic, accepted] : wanted) {
    if (topic.empty()) continue;
    const auto it = storage.topics().find(topic);
    if (it == storage.topics().end()) {
      throw InputError(
          path, 0,
          "configured topic " + topic + " is not in the bag; " + ListTopics(storage.topics()));
    }
    const BagTopic& bt = it->second;
    if (std::find(accepted.begin(), accepted.end(), bt.type) == accepted.end()) {
      std::string expected;
      for (const auto& a : accepted) expected += (expected.empty() ? "" : " or ") + a;
      throw InputError(path, 0,
                       "topic " + topic + " has type " + bt.type +
                           ", which is not supported here (expected " + expected + ")");
    }
    if (bt.serialization_format != kCdr) {
      throw InputError(bt.file, 0,
                       "topic " + topic + " is serialized as '" + bt.serialization_format +
                           "', which is not supported (fusemap decodes cdr)");
    }
    topics.push_back(topic);
  }
  return topics;
}

// The decoding of one message into the log, mirroring the ROS 1 reader's checks.
struct Reader {
  const BagStorage& storage;
  const RosbagOptions& options;

  int64_t Stamp(const Header& header, const StoredMessage& m, const std::string& file,
                const std::string& where) const {
    if (options.stamp == BagStamp::kRecord) return m.timestamp_ns;
    if (header.IsZero()) {
      throw InputError(file, 0,
                       where + ": header stamp is zero (use the record stamp for this bag)");
    }
    return header.StampNs();
  }

  void Imu(CdrReader& in, const StoredMessage& m, const std::string& file, const std::string& where,
           SensorLog& log) const {
    const ImuMsg msg = DecodeImu(in);
    ImuSample s;
    s.t_ns = Stamp(msg.header, m, file, where);
    s.acc = {msg.linear_acceleration[0], msg.linear_acceleration[1], msg.linear_acceleration[2]};
    s.gyro = {msg.angular_velocity[0], msg.angular_velocity[1], msg.angular_velocity[2]};
    if (!s.acc.allFinite() || !s.gyro.allFinite()) {
      throw InputError(file, 0, where + ": IMU values are not finite");
    }
    log.imu.push_back(s);
  }

  void Wheel(CdrReader& in, const StoredMessage& m, const std::string& file,
             const std::string& where, SensorLog& log) const {
    const SpeedMsg msg = DecodeSpeed(in, storage.topics().at(*m.topic).type);
    WheelSpeed w;
    w.t_ns = Stamp(msg.header, m, file, where);
    w.speed = msg.linear_x;
    if (!std::isfinite(w.speed)) throw InputError(file, 0, where + ": speed is not finite");
    log.wheel.push_back(w);
  }

  void Fix(CdrReader& in, const StoredMessage& m, const std::string& file, const std::string& where,
           SensorLog& log) const {
    const NavSatFixMsg msg = DecodeNavSatFix(in);
    GnssFix f;
    f.t_ns = Stamp(msg.header, m, file, where);
    f.status = std::max(0, msg.status + 1);
    f.lat_deg = msg.latitude;
    f.lon_deg = msg.longitude;
    f.alt_m = msg.altitude;
    const bool finite =
        std::isfinite(f.lat_deg) && std::isfinite(f.lon_deg) && std::isfinite(f.alt_m);
    if (!finite) {
      if (f.status == 0) return;  // "no fix" messages with NaN positions carry nothing
      throw InputError(file, 0, where + ": position is not finite but the status says fix");
    }
    if (std::abs(f.lat_deg) > 90.0 || std::abs(f.lon_deg) > 180.0) {
      throw InputError(file, 0,
                       where + ": latitude / longitude out of range: " + std::to_string(f.lat_deg) +
                           ", " + std::to_string(f.lon_deg));
    }
    const Eigen::Matrix3d cov = Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>(
        msg.position_covariance.data());
    if (msg.position_covariance_type == 0 || cov.isZero(0.0)) {  // COVARIANCE_TYPE_UNKNOWN
      const double s = options.gnss_unknown_sigma_m;
      f.cov_enu = Eigen::Matrix3d::Identity() * s * s;
    } else {
      if (!cov.allFinite() || (cov.diagonal().array() <= 0.0).any()) {
        throw InputError(file, 0, where + ": position covariance is not finite or not positive");
      }
      // Halves first: cov + cov^T overflows to inf for entries near the largest double.
      f.cov_enu = 0.5 * cov + 0.5 * cov.transpose();
    }
    log.gnss.push_back(f);
  }
};

// A cloud message of `file` decoded into a scan stamped by its header or its record time.
LidarScan DecodeScan(const uint8_t* data, size_t size, int64_t record_ns, BagStamp stamp,
                     bool check_stamp, const std::string& file, const std::string& where) {
  CdrReader in(data, size, file, where);
  sensor_msgs::PointCloud2 cloud;
  const Header header = DecodeCloud(in, cloud);
  if (stamp == BagStamp::kHeader && check_stamp && header.IsZero()) {
    throw InputError(file, 0, where + ": header stamp is zero (use the record stamp for this bag)");
  }
  const int64_t t = stamp == BagStamp::kRecord ? record_ns : header.StampNs();
  return rosbag_detail::DecodePointCloud2(cloud, t, file, where);
}

class Rosbag2ScanLoader final : public ScanLoader {
 public:
  struct Ref {
    size_t file = 0;
    int64_t id = 0;
  };
  Rosbag2ScanLoader(std::vector<std::string> files, std::string topic, BagStamp stamp,
                    std::vector<Ref> refs)
      : files_(std::move(files)), topic_(std::move(topic)), stamp_(stamp), refs_(std::move(refs)) {}

  LidarScan Load(const ScanInfo& info) const override {
    if (info.index >= refs_.size()) {
      throw InputError(info.path, 0,
                       "scan " + std::to_string(info.index) + " does not exist (the log has " +
                           std::to_string(refs_.size()) + ")");
    }
    const Ref& ref = refs_[info.index];
    const std::string& file = files_[ref.file];
    const std::string where = "topic " + topic_ + ", scan " + std::to_string(info.index);
    std::vector<uint8_t> data;
    int64_t record_ns = 0;
    if (!ReadStoredMessage(file, ref.id, data, &record_ns)) {
      throw InputError(file, 0, where + ": the message is no longer in the bag");
    }
    return DecodeScan(data.data(), data.size(), record_ns, stamp_, false, file, where);
  }

 private:
  std::vector<std::string> files_;
  std::string topic_;
  BagStamp stamp_;
  std::vector<Ref> refs_;
};

template <typename T>
void SortByTime(std::vector<T>& v) {
  std::stable_sort(v.begin(), v.end(), [](const T& a, const T& b) { return a.t_ns < b.t_ns; });
}

// Scans by stamp (stable), each with its storage reference.
void SortScans(SensorLog& log, std::vector<Rosbag2ScanLoader::Ref>& refs) {
  std::vector<size_t> order(log.scans.size());
  for (size_t i = 0; i < order.size(); ++i) order[i] = i;
  std::stable_sort(order.begin(), order.end(),
                   [&](size_t a, size_t b) { return log.scans[a].t_ns < log.scans[b].t_ns; });
  std::vector<ScanInfo> scans;
  std::vector<Rosbag2ScanLoader::Ref> sorted;
  for (size_t i : order) {
    scans.push_back(log.scans[i]);
    scans.back().index = scans.size() - 1;
    sorted.push_back(refs[i]);
  }
  log.scans = std::move(scans);
  refs = std::move(sorted);
}

}  // namespace

bool LooksLikeRosbag2(const std::string& path) {
  const fs::path p(path);
  std::error_code ec;
  if (fs::is_directory(p, ec)) return true;
  return fs::is_regular_file(p, ec) && (p.extension() == ".db3" || p.filename() == "metadata.yaml");
}

SensorLog ReadRosbag2(const std::string& path, const RosbagOptions& options) {
  RosbagTopics t = options.topics;
  std::vector<std::string> notes;
  if (options.select_by_type) {
    // The same rule as a ROS 1 bag's: an empty name takes the bag's one topic of that type.
    t = SelectBagTopics(ReadRosbag2Info(path).topics, options.topics, path, &notes);
  }
  if (t.imu.empty() && t.wheel.empty() && t.gnss.empty() && t.lidar.empty()) {
    throw ConfigError("rosbag.topics", "no topic configured (imu, wheel, gnss, lidar all empty)");
  }
  if (!(options.gnss_unknown_sigma_m > 0.0) || !std::isfinite(options.gnss_unknown_sigma_m)) {
    throw ConfigError(
        "rosbag.gnss_unknown_sigma_m",
        "must be finite and > 0, got " + std::to_string(options.gnss_unknown_sigma_m));
  }
  const BagMetadata meta = ReadBagMetadata(path);
  const BagStorage storage(meta);
  const std::vector<std::string> topics = SelectTopics(meta.folder, storage, t);

  SensorLog log;
  log.source = meta.folder;
  log.notes = notes;
  log.extrinsics = options.extrinsics;
  const Reader reader{storage, options};
  std::vector<Rosbag2ScanLoader::Ref> refs;
  std::map<std::string, size_t> counts;
  storage.ForEachMessage(topics, [&](const StoredMessage& m) {
    const std::string& topic = *m.topic;
    const std::string& file = storage.files()[m.file];
    const std::string where = Where(topic, counts[topic]++);
    CdrReader in(m.data, m.size, file, where);
    if (topic == t.imu) reader.Imu(in, m, file, where, log);
    if (topic == t.wheel) reader.Wheel(in, m, file, where, log);
    if (topic == t.gnss) reader.Fix(in, m, file, where, log);
    if (topic == t.lidar) {
      const LidarScan scan =
          DecodeScan(m.data, m.size, m.timestamp_ns, options.stamp, true, file, where);
      ScanInfo info;
      info.t_ns = scan.t_ns;
      info.t_start_ns = scan.t_start_ns;
      info.t_end_ns = scan.t_end_ns;
      info.path = file;
      log.scans.push_back(info);
      refs.push_back({m.file, m.id});
    }
  });

  SortByTime(log.imu);
  SortByTime(log.wheel);
  SortByTime(log.gnss);
  if (!log.scans.empty()) {
    SortScans(log, refs);
    log.loader = std::make_shared<Rosbag2ScanLoader>(storage.files(), t.lidar, options.stamp,
                                                     std::move(refs));
  }
  log.gnss_independent = !log.gnss.empty();
  return log;
}

BagInfo ReadRosbag2Info(const std::string& path) {
  const BagMetadata meta = ReadBagMetadata(path);
  const BagStorage storage(meta);
  BagInfo info;
  info.path = meta.folder;
  for (const std::string& f : meta.files) info.size_bytes += fs::file_size(f);
  bool any = false;
  for (const auto& [name, s] : storage.Stats()) {
    BagTopicInfo ti;
    ti.topic = name;
    ti.type = storage.topics().at(name).type;
    ti.count = s.count;
    ti.t_first_ns = s.t_first_ns;
    ti.t_last_ns = s.t_last_ns;
    if (ti.count > 1 && ti.t_last_ns > ti.t_first_ns) {
      // In double: the int64 difference of stamps far apart would overflow.
      const double span_s =
          1e-9 * (static_cast<double>(ti.t_last_ns) - static_cast<double>(ti.t_first_ns));
      ti.rate_hz = static_cast<double>(ti.count - 1) / span_s;
    }
    if (s.count > 0) {
      info.t_begin_ns = any ? std::min(info.t_begin_ns, s.t_first_ns) : s.t_first_ns;
      info.t_end_ns = any ? std::max(info.t_end_ns, s.t_last_ns) : s.t_last_ns;
      any = true;
    }
    info.messages += s.count;
    info.topics.push_back(ti);
  }
  return info;
}

}  // namespace fusemap
