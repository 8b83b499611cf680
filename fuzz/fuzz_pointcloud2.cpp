// sensor_msgs/PointCloud2 to LidarScan (io/src/rosbag_pointcloud.cpp), shared by the ROS 1 and
// ROS 2 readers, fed the message directly (no serialization in the way):
//   byte 0: field count (mod 8); per field 4 bytes: name (mod 11 of x y z intensity ring line
//   time t offset_time timestamp other), offset, datatype (mod 10), count;
//   then height (mod 5), width, point_step, row_step (2 bytes little endian), flags (bit 0
//   big endian, bits 1-2 the stamp: 0, 1 s, 1.6e9 s or ROS 1 time's largest), the rest is data.
#include "fuzz_scan_check.h"
#include "rosbag_pointcloud.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace fusemap;
  static const char* kNames[] = {"x",    "y", "z",           "intensity", "ring", "line",
                                 "time", "t", "offset_time", "timestamp", "other"};
  size_t pos = 0;
  auto next = [&]() -> uint8_t { return pos < size ? data[pos++] : 0; };
  sensor_msgs::PointCloud2 msg;
  msg.fields.resize(next() % 8);
  for (sensor_msgs::PointField& f : msg.fields) {
    f.name = kNames[next() % 11];
    f.offset = next();
    f.datatype = next() % 10;
    f.count = next();
  }
  msg.height = next() % 5;
  msg.width = next();
  msg.point_step = next();
  msg.row_step = next();
  msg.row_step |= static_cast<uint32_t>(next()) << 8;
  const uint8_t flags = next();
  msg.is_bigendian = flags & 1;
  const int64_t stamps[] = {0, 1000000000, 1600000000000000000, 4294967295999999999};
  const int64_t stamp_ns = stamps[(flags >> 1) & 3];
  if (pos < size) msg.data.assign(data + pos, data + size);
  LidarScan scan;
  if (!fuzz::TypedErrorOrResult([&] {
        scan = rosbag_detail::DecodePointCloud2(msg, stamp_ns, "cloud.bag", "topic /points");
      })) {
    return 0;
  }
  fuzz::RequireFiniteScan(scan, /*keeps_non_finite=*/false);
  fuzz::Require(scan.points.size() <= static_cast<size_t>(msg.height) * msg.width,
                "more points than height * width");
  fuzz::Require(scan.t_start_ns <= scan.t_end_ns, "scan ends before it starts");
  return 0;
}
