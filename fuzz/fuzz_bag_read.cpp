// The ROS1 bag reader (io/src/rosbag_reader.cpp, rosbag_pointcloud.cpp): the bag index, every
// supported topic of the seed bags (fuzz/make_seed_bag.cpp) and every scan of the log.
#include "fusemap/io/rosbag_reader.h"
#include "fuzz_scan_check.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace fusemap;
  const std::string path = fuzz::TempInput(data, size, "input.bag");
  fuzz::TypedErrorOrResult([&] { ReadBagInfo(path); });
  RosbagOptions options;
  options.topics = {"/imu", "/odom", "/fix", "/points"};
  options.stamp = size % 2 == 0 ? BagStamp::kHeader : BagStamp::kRecord;
  SensorLog log;
  if (!fuzz::TypedErrorOrResult([&] { log = ReadRosbag(path, options); })) return 0;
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
