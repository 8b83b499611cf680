#include "fusemap/io/sensor_log.h"

#include <algorithm>
#include <tuple>

#include "fusemap/core/error.h"

namespace fusemap {

std::vector<SensorEvent> SensorLog::Events() const {
  std::vector<SensorEvent> ev;
  ev.reserve(imu.size() + gnss.size() + wheel.size() + scans.size());
  for (size_t i = 0; i < imu.size(); ++i) ev.push_back({SensorKind::kImu, imu[i].t_ns, i});
  for (size_t i = 0; i < wheel.size(); ++i) ev.push_back({SensorKind::kWheel, wheel[i].t_ns, i});
  for (size_t i = 0; i < gnss.size(); ++i) ev.push_back({SensorKind::kGnss, gnss[i].t_ns, i});
  for (size_t i = 0; i < scans.size(); ++i) ev.push_back({SensorKind::kLidar, scans[i].t_ns, i});
  std::stable_sort(ev.begin(), ev.end(), [](const SensorEvent& a, const SensorEvent& b) {
    return std::make_tuple(a.t_ns, static_cast<int>(a.kind), a.index) <
           std::make_tuple(b.t_ns, static_cast<int>(b.kind), b.index);
  });
  return ev;
}

namespace {

// The loader of a log whose scan stamps were shifted: it loads from the stamps the reader gave
// (a reader may look its scans up by them) and shifts what it returns.
class ShiftedScanLoader final : public ScanLoader {
 public:
  ShiftedScanLoader(std::shared_ptr<const ScanLoader> inner, int64_t offset_ns)
      : inner_(std::move(inner)), offset_ns_(offset_ns) {}
  LidarScan Load(const ScanInfo& info) const override {
    ScanInfo original = info;
    original.t_ns += offset_ns_;
    original.t_start_ns += offset_ns_;
    original.t_end_ns += offset_ns_;
    LidarScan scan = inner_->Load(original);
    scan.t_ns -= offset_ns_;
    scan.t_start_ns -= offset_ns_;
    scan.t_end_ns -= offset_ns_;
    return scan;
  }

 private:
  std::shared_ptr<const ScanLoader> inner_;
  int64_t offset_ns_;
};

}  // namespace

void ShiftLidarClock(SensorLog* log, int64_t offset_ns) {
  if (offset_ns == 0) return;
  for (ScanInfo& s : log->scans) {
    s.t_ns -= offset_ns;
    s.t_start_ns -= offset_ns;
    s.t_end_ns -= offset_ns;
  }
  if (log->loader) log->loader = std::make_shared<ShiftedScanLoader>(log->loader, offset_ns);
}

LidarScan SensorLog::LoadScan(size_t i) const {
  if (i >= scans.size()) {
    throw Error("scan index " + std::to_string(i) + " out of range (log has " +
                std::to_string(scans.size()) + " scans)");
  }
  if (!loader) throw Error("log " + source + " has scans but no scan loader");
  return loader->Load(scans[i]);
}

}  // namespace fusemap
