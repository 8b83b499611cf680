// ShiftLidarClock: the scan stamps a log lists and the ones its loader returns move together,
// while the loader still finds each scan by the stamps its reader gave it.
#include "fusemap/io/sensor_log.h"

#include <gtest/gtest.h>

#include <memory>

#include "fusemap/core/error.h"

namespace fusemap {
namespace {

// A loader that, like a bag reader, finds the scan by its stamp and returns it with it.
class StampLoader final : public ScanLoader {
 public:
  LidarScan Load(const ScanInfo& info) const override {
    if (info.t_ns % 100 != 0) throw Error("no scan at " + std::to_string(info.t_ns));
    LidarScan s;
    s.t_ns = info.t_ns;
    s.t_start_ns = info.t_ns - 50;
    s.t_end_ns = info.t_ns + 50;
    s.has_point_times = true;
    s.points.push_back({1.f, 2.f, 3.f, 0.f, -0.02f, 0});
    return s;
  }
};

TEST(ShiftLidarClock, MovesListedAndLoadedStampsTogether) {
  SensorLog log;
  log.loader = std::make_shared<StampLoader>();
  for (int64_t i = 1; i <= 3; ++i)
    log.scans.push_back({i * 100, i * 100 - 50, i * 100 + 50, "", 0});
  ShiftLidarClock(&log, 7);
  EXPECT_EQ(log.scans[1].t_ns, 193);
  EXPECT_EQ(log.scans[1].t_start_ns, 143);
  EXPECT_EQ(log.scans[1].t_end_ns, 243);
  const LidarScan s = log.LoadScan(1);  // found at its original stamp 200
  EXPECT_EQ(s.t_ns, 193);
  EXPECT_EQ(s.t_start_ns, 143);
  EXPECT_EQ(s.t_end_ns, 243);
  EXPECT_FLOAT_EQ(s.points[0].dt_s, -0.02f);  // times within the sweep kept
  // A second shift adds to the first.
  ShiftLidarClock(&log, -7);
  EXPECT_EQ(log.LoadScan(2).t_ns, 300);
  EXPECT_EQ(log.scans[2].t_ns, 300);
}

TEST(ShiftLidarClock, ZeroLeavesTheLoaderAsItIs) {
  SensorLog log;
  log.loader = std::make_shared<StampLoader>();
  const ScanLoader* before = log.loader.get();
  ShiftLidarClock(&log, 0);
  EXPECT_EQ(log.loader.get(), before);
}

}  // namespace
}  // namespace fusemap
