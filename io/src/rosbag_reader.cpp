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
#include "rosbag_pointcloud.h"
#include "rosbag_tf.h"
#include "rosbag_validate.h"

namespace fusemap {
namespace {

constexpr const char* kImuType = "sensor_msgs/Imu";
constexpr const char* kOdometryType = "nav_msgs/Odometry";
constexpr const char* kTwistType = "geometry_msgs/TwistStamped";
constexpr const char* kFixType = "sensor_msgs/NavSatFix";
constexpr const char* kCloudType = "sensor_msgs/PointCloud2";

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

int64_t ToNs(const ros::Time& t) { return static_cast<int64_t>(t.toNSec()); }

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

struct Reader {
  const std::string& path;
  const RosbagOptions& options;

  std::string Where(const std::string& topic, size_t n) const {
    return "topic " + topic + ", message " + std::to_string(n);
  }

  int64_t Stamp(const std_msgs::Header& header, const rosbag::MessageInstance& m,
                const std::string& where) const {
    if (options.stamp == BagStamp::kRecord) return ToNs(m.getTime());
    if (header.stamp.isZero()) {
      throw InputError(path, 0,
                       where + ": header stamp is zero (use the record stamp for this bag)");
    }
    return ToNs(header.stamp);
  }

  template <typename Msg>
  boost::shared_ptr<Msg> Instantiate(const rosbag::MessageInstance& m,
                                     const std::string& where) const {
    boost::shared_ptr<Msg> msg = m.instantiate<Msg>();
    if (!msg) {
      throw InputError(path, 0,
                       where + ": the message (" + m.getDataType() + ", md5 " + m.getMD5Sum() +
                           ") does not match this reader's definition");
    }
    return msg;
  }

  void Imu(const rosbag::MessageInstance& m, size_t n, SensorLog& log) const {
    const std::string where = Where(m.getTopic(), n);
    const auto msg = Instantiate<sensor_msgs::Imu>(m, where);
    ImuSample s;
    s.t_ns = Stamp(msg->header, m, where);
    s.acc = {msg->linear_acceleration.x, msg->linear_acceleration.y, msg->linear_acceleration.z};
    s.gyro = {msg->angular_velocity.x, msg->angular_velocity.y, msg->angular_velocity.z};
    if (!s.acc.allFinite() || !s.gyro.allFinite()) {
      throw InputError(path, 0, where + ": IMU values are not finite");
    }
    log.imu.push_back(s);
  }

  void Wheel(const rosbag::MessageInstance& m, size_t n, SensorLog& log) const {
    const std::string where = Where(m.getTopic(), n);
    WheelSpeed w;
    if (m.getDataType() == kOdometryType) {
      const auto msg = Instantiate<nav_msgs::Odometry>(m, where);
      w.t_ns = Stamp(msg->header, m, where);
      w.speed = msg->twist.twist.linear.x;
    } else {
      const auto msg = Instantiate<geometry_msgs::TwistStamped>(m, where);
      w.t_ns = Stamp(msg->header, m, where);
      w.speed = msg->twist.linear.x;
    }
    if (!std::isfinite(w.speed)) throw InputError(path, 0, where + ": speed is not finite");
    log.wheel.push_back(w);
  }

  void Fix(const rosbag::MessageInstance& m, size_t n, SensorLog& log) const {
    const std::string where = Where(m.getTopic(), n);
    const auto msg = Instantiate<sensor_msgs::NavSatFix>(m, where);
    GnssFix f;
    f.t_ns = Stamp(msg->header, m, where);
    f.status = std::max(0, msg->status.status + 1);
    f.lat_deg = msg->latitude;
    f.lon_deg = msg->longitude;
    f.alt_m = msg->altitude;
    const bool finite =
        std::isfinite(f.lat_deg) && std::isfinite(f.lon_deg) && std::isfinite(f.alt_m);
    if (!finite) {
      if (f.status == 0) return;  // "no fix" messages with NaN positions carry nothing
      throw InputError(path, 0, where + ": position is not finite but the status says fix");
    }
    if (std::abs(f.lat_deg) > 90.0 || std::abs(f.lon_deg) > 180.0) {
      throw InputError(path, 0,
                       where + ": latitude / longitude out of range: " + std::to_string(f.lat_deg) +
                           ", " + std::to_string(f.lon_deg));
    }
    const Eigen::Matrix3d cov = Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>(
        msg->position_covariance.data());
    const bool unknown =
        msg->position_covariance_type == sensor_msgs::NavSatFix::COVARIANCE_TYPE_UNKNOWN ||
        cov.isZero(0.0);
    if (unknown) {
      const double s = options.gnss_unknown_sigma_m;
      f.cov_enu = Eigen::Matrix3d::Identity() * s * s;
    } else {
      if (!cov.allFinite() || (cov.diagonal().array() <= 0.0).any()) {
        throw InputError(path, 0, where + ": position covariance is not finite or not positive");
      }
      // Halves first: cov + cov^T overflows to inf for entries near the largest double.
      f.cov_enu = 0.5 * cov + 0.5 * cov.transpose();
    }
    log.gnss.push_back(f);
  }
};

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

// The frame of the first message of a sensor's topic: the header's frame, for odometry the
// child frame (the one the twist is given in).
// Per-sample variances of the first IMU and odometry messages (0: not stated).
struct StatedVariance {
  double gyro = 0, acc = 0, speed = 0, lateral = 0, vertical = 0;
};

// The largest of three diagonal variances, 0 when the message states none (ROS: element 0 is
// -1 for "unknown", all zero for "not given").
double MaxVariance(double a, double b, double c) {
  if (!(a > 0) || !(b > 0) || !(c > 0) || !std::isfinite(a + b + c)) return 0.0;
  return std::max({a, b, c});
}
double Variance(double a) { return a > 0 && std::isfinite(a) ? a : 0.0; }

// A message that does not instantiate is left to the sensor's reader, which says why.
void RecordFrame(const rosbag::MessageInstance& m, const RosbagTopics& t,
                 rosbag_detail::SensorFrames* frames, StatedVariance* var) {
  const std::string& topic = m.getTopic();
  if (topic == t.imu) {
    const auto msg = m.instantiate<sensor_msgs::Imu>();
    if (!msg) return;
    frames->imu = msg->header.frame_id;
    const auto& g = msg->angular_velocity_covariance;
    const auto& a = msg->linear_acceleration_covariance;
    var->gyro = MaxVariance(g[0], g[4], g[8]);
    var->acc = MaxVariance(a[0], a[4], a[8]);
  }
  if (topic == t.lidar) {
    const auto msg = m.instantiate<sensor_msgs::PointCloud2>();
    if (!msg) return;
    frames->lidar = msg->header.frame_id;
  }
  if (topic == t.gnss) {
    const auto msg = m.instantiate<sensor_msgs::NavSatFix>();
    if (!msg) return;
    frames->gnss = msg->header.frame_id;
  }
  if (topic == t.wheel) {
    if (m.getDataType() == kOdometryType) {
      const auto msg = m.instantiate<nav_msgs::Odometry>();
      if (!msg) return;
      frames->wheel = msg->child_frame_id.empty() ? msg->header.frame_id : msg->child_frame_id;
      var->speed = Variance(msg->twist.covariance[0]);
      var->lateral = Variance(msg->twist.covariance[7]);
      var->vertical = Variance(msg->twist.covariance[14]);
    } else if (const auto msg = m.instantiate<geometry_msgs::TwistStamped>()) {
      frames->wheel = msg->header.frame_id;
    }
  }
}

// Mean sample interval of a sorted stream [s]; 0 below two samples.
template <typename T>
double MeanInterval(const std::vector<T>& v) {
  if (v.size() < 2) return 0.0;
  return NsToSec(v.back().t_ns - v.front().t_ns) / static_cast<double>(v.size() - 1);
}

// Per-sample variance * sample interval = the white-noise density squared.
StatedNoise StatedDensities(const StatedVariance& var, const SensorLog& log) {
  StatedNoise n;
  const double dt_imu = MeanInterval(log.imu), dt_wheel = MeanInterval(log.wheel);
  n.gyro_white = std::sqrt(var.gyro * dt_imu);
  n.acc_white = std::sqrt(var.acc * dt_imu);
  n.wheel_speed = std::sqrt(var.speed * dt_wheel);
  n.wheel_lateral = std::sqrt(var.lateral * dt_wheel);
  n.wheel_vertical = std::sqrt(var.vertical * dt_wheel);
  char text[400];
  std::snprintf(text, sizeof(text),
                "stated by the bag's first messages: IMU angular velocity variance %g (rad/s)^2 "
                "and linear acceleration %g (m/s^2)^2 at %.1f Hz; odometry twist variances %g, "
                "%g, %g (m/s)^2 (x, y, z) at %.1f Hz (0: none)",
                var.gyro, var.acc, dt_imu > 0 ? 1.0 / dt_imu : 0.0, var.speed, var.lateral,
                var.vertical, dt_wheel > 0 ? 1.0 / dt_wheel : 0.0);
  n.source = text;
  return n;
}

template <typename T>
void SortByTime(std::vector<T>& v) {
  std::stable_sort(v.begin(), v.end(), [](const T& a, const T& b) { return a.t_ns < b.t_ns; });
}

}  // namespace

SensorLog ReadRosbag(const std::string& path, const RosbagOptions& options) {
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
  rosbag::Bag bag;
  OpenBag(bag, path);
  const auto types = Guarded(path, "cannot read the bag index", [&] { return TopicTypes(bag); });
  std::vector<std::string> notes;
  RosbagTopics t = configured;
  if (options.select_by_type) {
    const auto infos = Guarded(path, "cannot read the bag index", [&] { return TopicInfos(bag); });
    t = SelectBagTopics(infos, configured, path, &notes);
  } else {
    CheckTopics(t, types, path);
  }
  std::vector<std::string> topics;
  for (const std::string* name : {&t.imu, &t.wheel, &t.gnss, &t.lidar}) {
    if (!name->empty()) topics.push_back(*name);
  }
  const bool has_tf = types.count("/tf_static") > 0;
  const auto tf_edges =
      has_tf ? Guarded(path, "cannot read /tf_static", [&] { return ReadStaticTf(bag, path); })
             : std::vector<rosbag_detail::StaticTransform>{};
  rosbag_detail::SensorFrames frames;
  StatedVariance variance;

  SensorLog log;
  log.source = path;
  log.extrinsics = options.extrinsics;
  const Reader reader{path, options};
  std::vector<std::pair<int64_t, RosbagScanLoader::Ref>> scan_refs;
  std::map<std::string, size_t> counts;
  Guarded(path, "cannot read the messages", [&] {
    rosbag::View view(bag, rosbag::TopicQuery(topics));
    ros::Time last_record;
    size_t same_record = 0;
    for (const rosbag::MessageInstance& m : view) {
      const std::string& topic = m.getTopic();
      const size_t n = counts[topic]++;
      if (n == 0) RecordFrame(m, t, &frames, &variance);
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
        scan_refs.push_back({stamp, {m.getTime(), same_record}});
      }
    }
  });

  SortByTime(log.imu);
  SortByTime(log.wheel);
  SortByTime(log.gnss);
  if (!log.scans.empty()) {
    std::vector<size_t> order(log.scans.size());
    for (size_t i = 0; i < order.size(); ++i) order[i] = i;
    std::stable_sort(order.begin(), order.end(),
                     [&](size_t a, size_t b) { return log.scans[a].t_ns < log.scans[b].t_ns; });
    std::vector<ScanInfo> scans;
    std::vector<RosbagScanLoader::Ref> refs;
    for (size_t i : order) {
      scans.push_back(log.scans[i]);
      scans.back().index = scans.size() - 1;
      refs.push_back(scan_refs[i].second);
    }
    log.scans = std::move(scans);
    log.loader = std::make_shared<RosbagScanLoader>(path, t.lidar, options.stamp, std::move(refs));
  }
  log.gnss_independent = !log.gnss.empty();
  rosbag_detail::ApplyStaticTransforms(tf_edges, has_tf, frames, &log.extrinsics, &notes);
  log.stated_noise = StatedDensities(variance, log);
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
