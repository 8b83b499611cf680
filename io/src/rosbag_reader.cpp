#include "fusemap/io/rosbag_reader.h"

#include <console_bridge/console.h>
#include <geometry_msgs/TwistStamped.h>
#include <nav_msgs/Odometry.h>
#include <rosbag/bag.h>
#include <rosbag/view.h>
#include <sensor_msgs/Imu.h>
#include <sensor_msgs/NavSatFix.h>
#include <sensor_msgs/PointCloud2.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <map>
#include <sstream>

#include "fusemap/core/conventions.h"
#include "fusemap/core/error.h"
#include "fusemap/io/topic_select.h"
#include "rosbag_messages_ros1.h"
#include "rosbag_pointcloud.h"
#include "rosbag_tf.h"
#include "rosbag_validate.h"

namespace fusemap {
namespace {

using rosbag_detail::kCloudType;
using rosbag_detail::kFixType;
using rosbag_detail::kImuType;
using rosbag_detail::kOdometryType;
using rosbag_detail::kTwistType;
using rosbag_detail::ToNs;

// Runs f, turning the library's exceptions (rosbag::BagException, ros serialization overruns,
// bz2 / lz4 failures, std::bad_alloc on a corrupt length) into an InputError naming the bag.
template <typename F>
auto Guarded(const std::string& path, const std::string& what, F&& f) -> decltype(f()) {
  try {
    return f();
  } catch (const Error&) {
    throw;
  } catch (const std::bad_alloc&) {
    throw InputError(path, 0, what + ": corrupt bag (a record claims more memory than available)");
  } catch (const std::exception& e) {
    throw InputError(path, 0, what + ": " + e.what());
  }
}

// validate: walk the whole bag first (rosbag_storage crashes on some corrupt bags; see
// rosbag_validate.h). The scan loader skips it for a bag already read.
void OpenBag(rosbag::Bag& bag, const std::string& path, bool validate = true) {
  if (!std::filesystem::is_regular_file(path)) throw InputError(path, 0, "no such bag file");
  // rosbag_storage and cpp_common log through console_bridge to stderr; fusemap's libraries do
  // not print, every failure reaches the caller as an exception instead.
  console_bridge::setLogLevel(console_bridge::CONSOLE_BRIDGE_LOG_NONE);
  if (validate) rosbag_detail::ValidateBagStructure(path);
  Guarded(path, "cannot open the bag", [&] { bag.open(path, rosbag::bagmode::Read); });
}

// topic -> datatype of every connection in the bag.
std::map<std::string, std::string> TopicTypes(const rosbag::Bag& bag) {
  rosbag::View view(bag);
  std::map<std::string, std::string> out;
  for (const rosbag::ConnectionInfo* c : view.getConnections()) out[c->topic] = c->datatype;
  return out;
}

std::string ListTopics(const std::map<std::string, std::string>& topics) {
  if (topics.empty()) return "the bag has no topics";
  std::ostringstream os;
  os << "the bag has:";
  for (const auto& [topic, type] : topics) os << " " << topic << " (" << type << ")";
  return os.str();
}

// Every topic of an open bag with its type, count, first / last record time and rate.
std::vector<BagTopicInfo> TopicInfos(const rosbag::Bag& bag) {
  std::vector<BagTopicInfo> out;
  for (const auto& [topic, type] : TopicTypes(bag)) {
    rosbag::View v(bag, rosbag::TopicQuery(topic));
    BagTopicInfo ti;
    ti.topic = topic;
    ti.type = type;
    ti.count = v.size();
    if (ti.count > 0) {
      ti.t_first_ns = ToNs(v.getBeginTime());
      ti.t_last_ns = ToNs(v.getEndTime());
    }
    if (ti.count > 1 && ti.t_last_ns > ti.t_first_ns) {
      // In double: the int64 difference of stamps far apart would overflow.
      const double span_s =
          1e-9 * (static_cast<double>(ti.t_last_ns) - static_cast<double>(ti.t_first_ns));
      ti.rate_hz = static_cast<double>(ti.count - 1) / span_s;
    }
    out.push_back(ti);
  }
  return out;
}

// The configured topics checked against the bag (every name must exist with a type its reader
// understands; an empty name is not read).
void CheckTopics(const RosbagTopics& t, const std::map<std::string, std::string>& types,
                 const std::string& path) {
  const std::vector<std::pair<std::string, std::vector<std::string>>> wanted = {
      {t.imu, {kImuType}},
      {t.wheel, {kOdometryType, kTwistType}},
      {t.gnss, {kFixType}},
      {t.lidar, {kCloudType}}};
  for (const auto& [topic, accepted] : wanted) {
    if (topic.empty()) continue;
    const auto it = types.find(topic);
    if (it == types.end()) {
      throw InputError(path, 0,
                       "configured topic " + topic + " is not in the bag; " + ListTopics(types));
    }
    if (std::find(accepted.begin(), accepted.end(), it->second) == accepted.end()) {
      std::string expected;
      for (const auto& a : accepted) expected += (expected.empty() ? "" : " or ") + a;
      throw InputError(path, 0,
                       "topic " + topic + " has type " + it->second +
                           ", which is not supported here (expected " + expected + ")");
    }
  }
}

// The edges of every tf2_msgs/TFMessage on /tf_static.
std::vector<rosbag_detail::StaticTransform> ReadStaticTf(const rosbag::Bag& bag,
                                                         const std::string& path) {
  std::vector<rosbag_detail::StaticTransform> edges;
  rosbag::View view(bag, rosbag::TopicQuery("/tf_static"));
  size_t n = 0;
  for (const rosbag::MessageInstance& m : view) {
    const auto msg = m.instantiate<rosbag_detail::TfMessage>();
    if (!msg) {
      throw InputError(path, 0,
                       "topic /tf_static, message " + std::to_string(n) + ": type " +
                           m.getDataType() + " (md5 " + m.getMD5Sum() +
                           ") is not tf2_msgs/TFMessage");
    }
    for (auto& e : rosbag_detail::ToStaticTransforms(*msg)) edges.push_back(std::move(e));
    ++n;
  }
  return edges;
}

class RosbagScanLoader final : public ScanLoader {
 public:
  struct Ref {
    ros::Time record_time;
    size_t occurrence = 0;  // among this topic's messages with the same record time
  };
  RosbagScanLoader(std::string path, std::string topic, BagStamp stamp, std::vector<Ref> refs)
      : path_(std::move(path)), topic_(std::move(topic)), stamp_(stamp), refs_(std::move(refs)) {}

  LidarScan Load(const ScanInfo& info) const override {
    if (info.index >= refs_.size()) {
      throw InputError(path_, 0,
                       "scan " + std::to_string(info.index) + " does not exist (the log has " +
                           std::to_string(refs_.size()) + ")");
    }
    const Ref& ref = refs_[info.index];
    const std::string where = "topic " + topic_ + ", scan " + std::to_string(info.index);
    rosbag::Bag bag;
    OpenBag(bag, path_, /*validate=*/false);
    return Guarded(path_, where, [&] {
      rosbag::View view(bag, rosbag::TopicQuery(topic_), ref.record_time, ref.record_time);
      size_t k = 0;
      for (const rosbag::MessageInstance& m : view) {
        if (k++ != ref.occurrence) continue;
        const auto msg = m.instantiate<sensor_msgs::PointCloud2>();
        if (!msg) throw InputError(path_, 0, where + ": not a sensor_msgs/PointCloud2");
        const int64_t t = stamp_ == BagStamp::kRecord ? ToNs(m.getTime()) : ToNs(msg->header.stamp);
        return rosbag_detail::DecodePointCloud2(*msg, t, path_, where);
      }
      throw InputError(path_, 0, where + ": the message is no longer in the bag");
    });
  }

 private:
  std::string path_, topic_;
  BagStamp stamp_;
  std::vector<Ref> refs_;
};

template <typename T>
void SortByTime(std::vector<T>& v) {
  std::stable_sort(v.begin(), v.end(), [](const T& a, const T& b) { return a.t_ns < b.t_ns; });
}

void CheckOptions(const RosbagOptions& options) {
  const RosbagTopics& configured = options.topics;
  if (!options.select_by_type && configured.imu.empty() && configured.wheel.empty() &&
      configured.gnss.empty() && configured.lidar.empty()) {
    throw ConfigError("rosbag.topics", "no topic configured (imu, wheel, gnss, lidar all empty)");
  }
  if (!(options.gnss_unknown_sigma_m > 0.0) || !std::isfinite(options.gnss_unknown_sigma_m)) {
    throw ConfigError(
        "rosbag.gnss_unknown_sigma_m",
        "must be finite and > 0, got " + std::to_string(options.gnss_unknown_sigma_m));
  }
}

// The topics to read: chosen by type, or the configured ones checked against the bag.
RosbagTopics ChooseTopics(const rosbag::Bag& bag, const std::map<std::string, std::string>& types,
                          const RosbagOptions& options, const std::string& path,
                          std::vector<std::string>* notes) {
  if (!options.select_by_type) {
    CheckTopics(options.topics, types, path);
    return options.topics;
  }
  const auto infos = Guarded(path, "cannot read the bag index", [&] { return TopicInfos(bag); });
  return SelectBagTopics(infos, options.topics, path, notes);
}

// The scans in stamp order (a bag is in record order), each with its place in the bag.
void SortScans(const std::vector<RosbagScanLoader::Ref>& refs_in_bag, const std::string& path,
               const std::string& topic, BagStamp stamp, SensorLog* log) {
  std::vector<size_t> order(log->scans.size());
  for (size_t i = 0; i < order.size(); ++i) order[i] = i;
  std::stable_sort(order.begin(), order.end(),
                   [&](size_t a, size_t b) { return log->scans[a].t_ns < log->scans[b].t_ns; });
  std::vector<ScanInfo> scans;
  std::vector<RosbagScanLoader::Ref> refs;
  for (size_t i : order) {
    scans.push_back(log->scans[i]);
    scans.back().index = scans.size() - 1;
    refs.push_back(refs_in_bag[i]);
  }
  log->scans = std::move(scans);
  log->loader = std::make_shared<RosbagScanLoader>(path, topic, stamp, std::move(refs));
}

}  // namespace

SensorLog ReadRosbag(const std::string& path, const RosbagOptions& options) {
  CheckOptions(options);
  rosbag::Bag bag;
  OpenBag(bag, path);
  const auto types = Guarded(path, "cannot read the bag index", [&] { return TopicTypes(bag); });
  std::vector<std::string> notes;
  const RosbagTopics t = ChooseTopics(bag, types, options, path, &notes);
  std::vector<std::string> topics;
  for (const std::string* name : {&t.imu, &t.wheel, &t.gnss, &t.lidar}) {
    if (!name->empty()) topics.push_back(*name);
  }
  const bool has_tf = types.count("/tf_static") > 0;
  const auto tf_edges =
      has_tf ? Guarded(path, "cannot read /tf_static", [&] { return ReadStaticTf(bag, path); })
             : std::vector<rosbag_detail::StaticTransform>{};
  rosbag_detail::SensorFrames frames;
  rosbag_detail::StatedVariance variance;

  SensorLog log;
  log.source = path;
  log.extrinsics = options.extrinsics;
  const rosbag_detail::MessageReader reader{path, options};
  std::vector<RosbagScanLoader::Ref> scan_refs;
  std::map<std::string, size_t> counts;
  Guarded(path, "cannot read the messages", [&] {
    rosbag::View view(bag, rosbag::TopicQuery(topics));
    ros::Time last_record;
    size_t same_record = 0;
    for (const rosbag::MessageInstance& m : view) {
      const std::string& topic = m.getTopic();
      const size_t n = counts[topic]++;
      if (n == 0) rosbag_detail::RecordFrame(m, t, &frames, &variance);
      if (topic == t.imu) reader.Imu(m, n, log);
      if (topic == t.wheel) reader.Wheel(m, n, log);
      if (topic == t.gnss) reader.Fix(m, n, log);
      if (topic == t.lidar) {
        same_record = (!scan_refs.empty() && m.getTime() == last_record) ? same_record + 1 : 0;
        last_record = m.getTime();
        const std::string where = reader.Where(topic, n);
        const auto msg = reader.Instantiate<sensor_msgs::PointCloud2>(m, where);
        const int64_t stamp = reader.Stamp(msg->header, m, where);
        const LidarScan scan = rosbag_detail::DecodePointCloud2(*msg, stamp, path, where);
        if (n == 0) {
          const std::string field = rosbag_detail::DescribePointTime(*msg);
          notes.push_back(field.empty() ? "lidar " + topic +
                                              ": the clouds have no per-point time field (time, "
                                              "t, offset_time, timestamp): scans not deskewed"
                                        : "lidar " + topic + ": per-point time from " + field);
        }
        ScanInfo info;
        info.t_ns = scan.t_ns;
        info.t_start_ns = scan.t_start_ns;
        info.t_end_ns = scan.t_end_ns;
        info.path = path;
        log.scans.push_back(info);
        scan_refs.push_back({m.getTime(), same_record});
      }
    }
  });

  SortByTime(log.imu);
  SortByTime(log.wheel);
  SortByTime(log.gnss);
  if (!log.scans.empty()) SortScans(scan_refs, path, t.lidar, options.stamp, &log);
  log.gnss_independent = !log.gnss.empty();
  rosbag_detail::ApplyStaticTransforms(tf_edges, has_tf, frames, &log.extrinsics, &notes);
  log.stated_noise = rosbag_detail::StatedDensities(variance, log);
  log.notes = std::move(notes);
  return log;
}

BagInfo ReadBagInfo(const std::string& path) {
  rosbag::Bag bag;
  OpenBag(bag, path);
  BagInfo info;
  info.path = path;
  info.size_bytes = std::filesystem::file_size(path);
  Guarded(path, "cannot read the bag index", [&] {
    rosbag::View all(bag);
    info.messages = all.size();
    if (info.messages > 0) {
      info.t_begin_ns = ToNs(all.getBeginTime());
      info.t_end_ns = ToNs(all.getEndTime());
    }
    info.topics = TopicInfos(bag);
  });
  return info;
}

}  // namespace fusemap
