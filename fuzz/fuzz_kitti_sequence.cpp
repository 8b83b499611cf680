// The KITTI odometry sequence reader (io/src/kitti_sequence.cpp): sequences/00/ with velodyne/,
// times.txt and calib.txt, and poses/00.txt two levels up, built from the input's parts
// (fuzz_support.h SplitParts):
//   part 0, first line: the number of sweeps (first character '1'..'4', else 1), then 'g' when
//     there is a poses file;
//   part 1: calib.txt;  part 2: times.txt;  part 3: poses/00.txt;  part 4: every sweep's bytes.
// Every sweep is then loaded.
#include "fusemap/io/kitti_sequence.h"
#include "fuzz_scan_check.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace fusemap;
  namespace fs = std::filesystem;
  const std::vector<std::string_view> parts = fuzz::SplitParts(fuzz::AsText(data, size), 5);
  const std::string_view control = parts[0].substr(0, parts[0].find('\n'));
  const size_t sweeps =
      !control.empty() && control[0] >= '1' && control[0] <= '4' ? control[0] - '0' : 1;
  const bool poses = control.find('g') != std::string_view::npos;
  auto part = [&](size_t i) { return i < parts.size() ? parts[i] : std::string_view(); };

  const fs::path root = fuzz::FreshTempFolder("kitti");
  const std::string seq = "kitti/sequences/00/";
  fuzz::WriteTempFile(seq + "calib.txt", part(1));
  fuzz::WriteTempFile(seq + "times.txt", part(2));
  if (poses) fuzz::WriteTempFile("kitti/poses/00.txt", part(3));
  for (size_t i = 0; i < sweeps; ++i) {
    fuzz::WriteTempFile(seq + "velodyne/00000" + std::to_string(i) + ".bin", part(4));
  }

  SensorLog log;
  if (!fuzz::TypedErrorOrResult(
          [&] { log = ReadKittiOdometrySequence((root / "sequences" / "00").string()); })) {
    return 0;
  }
  fuzz::Require(log.scans.size() == sweeps, "sweep count differs from the files");
  fuzz::Require(log.ground_truth.empty() || log.ground_truth.size() == sweeps,
                "ground truth count differs from the sweeps");
  for (const StampedPose& p : log.ground_truth) {
    fuzz::RequireFinite(p.p, "ground-truth position");
    fuzz::RequireFinite(p.q.coeffs(), "ground-truth rotation");
  }
  for (size_t i = 0; i < log.scans.size(); ++i) {
    fuzz::Require(i == 0 || log.scans[i].t_ns > log.scans[i - 1].t_ns, "stamps do not increase");
    LidarScan scan;
    if (fuzz::TypedErrorOrResult([&] { scan = log.LoadScan(i); })) {
      fuzz::RequireFiniteScan(scan, /*keeps_non_finite=*/false);
    }
  }
  return 0;
}
