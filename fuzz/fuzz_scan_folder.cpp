// The scan folder reader (io/src/scan_folder.cpp): a folder of PCD / PLY / .bin scans stamped by
// times.txt or by their file names, built from the input's parts (fuzz_support.h SplitParts):
//   part 0, first line: three letters, then the scans' file stems separated by blanks
//     letter 1: format  p = .pcd, l = .ply, anything else .bin
//     letter 2: where the scans are  S = Scans/, s = scans/, v = velodyne/, else the folder
//     letter 3: times.txt  r = in the folder, d = beside the scans, else none
//   part 1: times.txt;  parts 2..: the scan files' bytes (the last part for the remaining files).
// Every listed scan is then loaded.
#include <set>

#include "fusemap/io/scan_folder.h"
#include "fuzz_scan_check.h"

namespace {

std::vector<std::string> Stems(std::string_view line) {
  std::vector<std::string> stems;
  std::set<std::string> seen;
  size_t i = 0;
  while (i < line.size() && stems.size() < 4) {
    while (i < line.size() && (line[i] == ' ' || line[i] == '\t')) ++i;
    size_t j = i;
    while (j < line.size() && line[j] != ' ' && line[j] != '\t') ++j;
    if (j > i) {
      std::string stem = fusemap::fuzz::SafeStem(line.substr(i, j - i));
      if (seen.insert(stem).second) stems.push_back(stem);
    }
    i = j;
  }
  if (stems.empty()) stems.push_back("0");
  return stems;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace fusemap;
  namespace fs = std::filesystem;
  const std::vector<std::string_view> parts = fuzz::SplitParts(fuzz::AsText(data, size), 8);
  std::string_view control = parts[0].substr(0, parts[0].find('\n'));
  const char format = control.size() > 0 ? control[0] : 'b';
  const char where = control.size() > 1 ? control[1] : '-';
  const char times = control.size() > 2 ? control[2] : '-';
  control.remove_prefix(std::min<size_t>(3, control.size()));

  const fs::path root = fuzz::FreshTempFolder("scans");
  fs::path dir = root;
  if (where == 'S') dir /= "Scans";
  if (where == 's') dir /= "scans";
  if (where == 'v') dir /= "velodyne";
  const char* ext = format == 'p' ? ".pcd" : format == 'l' ? ".ply" : ".bin";
  const std::vector<std::string> stems = Stems(control);
  for (size_t i = 0; i < stems.size(); ++i) {
    const size_t part = std::min(parts.size() - 1, 2 + i);
    const std::string_view bytes = parts.size() > 2 ? parts[part] : std::string_view();
    fuzz::WriteTempFile(fs::relative(dir / (stems[i] + ext), fuzz::ProcessTempDir::Get()), bytes);
  }
  if ((times == 'r' || times == 'd') && parts.size() > 1) {
    const fs::path at = (times == 'r' ? root : dir) / "times.txt";
    fuzz::WriteTempFile(fs::relative(at, fuzz::ProcessTempDir::Get()), parts[1]);
  }

  SensorLog log;
  if (!fuzz::TypedErrorOrResult([&] { log = ReadScanFolder(root.string()); })) return 0;
  fuzz::Require(log.scans.size() == stems.size(), "scan count differs from the files");
  fuzz::Require(log.loader != nullptr, "scans without a loader");
  for (size_t i = 0; i < log.scans.size(); ++i) {
    const ScanInfo& s = log.scans[i];
    fuzz::Require(s.index == i, "scan index out of order");
    fuzz::Require(i == 0 || s.t_ns > log.scans[i - 1].t_ns, "scan stamps do not increase");
    LidarScan scan;
    if (!fuzz::TypedErrorOrResult([&] { scan = log.LoadScan(i); })) continue;
    fuzz::Require(scan.t_ns == s.t_ns, "loaded scan stamp differs from the listing");
    fuzz::RequireFiniteScan(scan, /*keeps_non_finite=*/format == 'p');
  }
  return 0;
}
