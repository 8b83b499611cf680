// A whole ROS 2 bag (io/src/rosbag2_reader.cpp and the storage, metadata and CDR pieces behind
// it): the input's messages written with sqlite3 into a rosbag2 folder (tests/io's writer), then
// read as ReadRosbag2 reads it, every scan loaded and ReadRosbag2Info asked.
//   byte 0: bit 0 the record stamp (else the header's), bits 1-2 the wheel topic's type
//     (Odometry, TwistStamped, TwistWithCovarianceStamped), bit 3 a second storage file for the
//     second half of the messages;
//   then up to 32 messages, each: topic (mod 4 of /imu /odom /fix /points), record time
//     (1 s + byte * 10 ms), payload length (2 bytes little endian, cut to what is left), the
//     CDR payload.
// Only the topics that have messages are configured.
#include "fusemap/io/rosbag2_reader.h"
#include "fuzz_scan_check.h"
#include "rosbag2_messages.h"
#include "rosbag2_test_writer.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace fusemap;
  using namespace fusemap::rosbag2_detail;
  if (size < 1) return 0;
  const uint8_t flags = data[0];
  const char* wheel_types[] = {kOdometryType, kTwistType, kTwistCovType, kTwistType};
  const std::pair<const char*, const char*> topics[] = {{"/imu", kImuType},
                                                        {"/odom", wheel_types[(flags >> 1) & 3]},
                                                        {"/fix", kFixType},
                                                        {"/points", kCloudType}};
  struct Message {
    int topic;
    int64_t t_ns;
    std::vector<uint8_t> bytes;
  };
  std::vector<Message> messages;
  size_t pos = 1;
  while (pos + 4 <= size && messages.size() < 32) {
    Message m;
    m.topic = data[pos] % 4;
    m.t_ns = 1000000000LL + 10000000LL * data[pos + 1];
    const size_t n = std::min<size_t>(data[pos + 2] | (data[pos + 3] << 8), size - pos - 4);
    m.bytes.assign(data + pos + 4, data + pos + 4 + n);
    pos += 4 + n;
    // The writer would store an empty blob as NULL, which the schema refuses.
    if (!m.bytes.empty()) messages.push_back(std::move(m));
  }
  const std::filesystem::path dir = fuzz::FreshTempFolder("bag2");
  {
    test::Rosbag2Writer writer(dir);
    for (size_t i = 0; i < messages.size(); ++i) {
      if ((flags & 8) && i == messages.size() / 2) writer.NextFile();
      const Message& m = messages[i];
      writer.Write(topics[m.topic].first, topics[m.topic].second, m.t_ns, m.bytes);
    }
  }
  // The topics the bag has (a configured topic the bag lacks is refused up front).
  bool has[4] = {false, false, false, false};
  for (const Message& m : messages) has[m.topic] = true;
  RosbagOptions options;
  options.topics.imu = has[0] ? "/imu" : "";
  options.topics.wheel = has[1] ? "/odom" : "";
  options.topics.gnss = has[2] ? "/fix" : "";
  options.topics.lidar = has[3] ? "/points" : "";
  options.stamp = flags & 1 ? BagStamp::kRecord : BagStamp::kHeader;
  fuzz::TypedErrorOrResult([&] { ReadRosbag2Info(dir.string()); });
  SensorLog log;
  if (!fuzz::TypedErrorOrResult([&] { log = ReadRosbag2(dir.string(), options); })) return 0;
  for (const ImuSample& s : log.imu) {
    fuzz::RequireFinite(s.acc, "specific force");
    fuzz::RequireFinite(s.gyro, "angular rate");
  }
  for (const WheelSpeed& w : log.wheel) fuzz::RequireFinite(w.speed, "wheel speed");
  for (const GnssFix& f : log.gnss) {
    fuzz::RequireFinite(Eigen::Vector3d(f.lat_deg, f.lon_deg, f.alt_m), "fix position");
    fuzz::RequireFinite(f.cov_enu, "fix covariance");
  }
  for (size_t i = 0; i < log.scans.size(); ++i) {
    LidarScan scan;
    if (fuzz::TypedErrorOrResult([&] { scan = log.LoadScan(i); })) {
      fuzz::RequireFiniteScan(scan, /*keeps_non_finite=*/false);
    }
  }
  return 0;
}
