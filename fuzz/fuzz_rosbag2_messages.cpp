// The CDR decoders of the ROS 2 bag reader (io/src/cdr_reader.cpp, rosbag2_messages.cpp) and the
// point-cloud decoding behind them (rosbag_pointcloud.cpp): byte 0 picks the message type (Imu,
// Odometry, TwistStamped, TwistWithCovarianceStamped, NavSatFix, PointCloud2), the rest is the
// serialized message with its encapsulation header. A decoded cloud becomes a scan, which must
// hold finite values only.
#include "fuzz_scan_check.h"
#include "rosbag2_messages.h"
#include "rosbag_pointcloud.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace fusemap;
  using namespace fusemap::rosbag2_detail;
  if (size < 1) return 0;
  const std::string file = "bag_0.db3", where = "topic /x, message 0";
  const int kind = data[0] % 6;
  fuzz::TypedErrorOrResult([&] {
    CdrReader in(data + 1, size - 1, file, where);
    switch (kind) {
      case 0:
        DecodeImu(in);
        break;
      case 1:
        DecodeSpeed(in, kOdometryType);
        break;
      case 2:
        DecodeSpeed(in, kTwistType);
        break;
      case 3:
        DecodeSpeed(in, kTwistCovType);
        break;
      case 4:
        DecodeNavSatFix(in);
        break;
      default: {
        sensor_msgs::PointCloud2 cloud;
        const Header header = DecodeCloud(in, cloud);
        const LidarScan scan =
            rosbag_detail::DecodePointCloud2(cloud, header.StampNs(), file, where);
        fuzz::RequireFiniteScan(scan, /*keeps_non_finite=*/false);
        fuzz::Require(scan.t_start_ns <= scan.t_end_ns, "scan ends before it starts");
      }
    }
  });
  return 0;
}
