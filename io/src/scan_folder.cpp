#include "fusemap/io/scan_folder.h"

#include <algorithm>
#include <charconv>
#include <cstdint>
#include <filesystem>
#include <optional>
#include <system_error>

#include "fusemap/core/error.h"
#include "fusemap/io/kitti_time.h"
#include "fusemap/io/kitti_velodyne.h"
#include "fusemap/io/pcd.h"
#include "fusemap/io/ply.h"
#include "kitti_text.h"

namespace fusemap {
namespace {

namespace fs = std::filesystem;

constexpr const char* kScanSubfolders[] = {"Scans", "scans", "velodyne"};

std::optional<ScanFileFormat> FormatOf(const fs::path& p) {
  const std::string ext = p.extension().string();
  if (ext == ".pcd") return ScanFileFormat::kPcd;
  if (ext == ".ply") return ScanFileFormat::kPly;
  if (ext == ".bin") return ScanFileFormat::kKittiBin;
  return std::nullopt;
}

bool IsRegularFile(const fs::path& p) {
  std::error_code ec;
  return fs::is_regular_file(p, ec);
}

bool IsDigits(std::string_view s) {
  return !s.empty() && std::all_of(s.begin(), s.end(), [](char c) { return c >= '0' && c <= '9'; });
}

// A decimal number without sign or exponent: digits, optionally '.' and more digits.
bool IsPlainDecimal(std::string_view s) {
  const size_t dot = s.find('.');
  if (dot == std::string_view::npos) return IsDigits(s);
  const std::string_view a = s.substr(0, dot), b = s.substr(dot + 1);
  return (IsDigits(a) || a.empty()) && (IsDigits(b) || b.empty()) && !(a.empty() && b.empty());
}

// The stamp a numeric file stem stands for (see the header); nullopt when it is not a number.
std::optional<int64_t> StampFromStem(const std::string& stem, const std::string& file) {
  if (!IsPlainDecimal(stem)) return std::nullopt;
  std::string_view s = stem;
  while (s.size() > 1 && s[0] == '0' && s[1] != '.') s.remove_prefix(1);  // leading zeros
  if (IsDigits(s)) {
    uint64_t v = 0;
    const auto [ptr, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
    if (ec != std::errc() || ptr != s.data() + s.size() || v > static_cast<uint64_t>(INT64_MAX)) {
      throw InputError(file, 0, "file name '" + stem + "' is too large for a stamp");
    }
    if (v > 1000000000000ULL) return static_cast<int64_t>(v);  // nanoseconds
    if (v > 9000000000ULL) {
      throw InputError(file, 0, "file name '" + stem + "' is too large for a stamp in seconds");
    }
    return static_cast<int64_t>(v) * 1000000000LL;  // seconds
  }
  return ParseSecondsToNs(s, file, 0);
}

// Sorts by name, or by value when every stem is a number.
void SortScanFiles(std::vector<fs::path>* files) {
  std::vector<std::pair<long double, fs::path>> by_value;
  for (const fs::path& f : *files) {
    const std::string stem = f.stem().string();
    if (!IsPlainDecimal(stem)) {
      std::sort(files->begin(), files->end(),
                [](const fs::path& a, const fs::path& b) { return a.filename() < b.filename(); });
      return;
    }
    by_value.emplace_back(std::stold(stem), f);
  }
  std::stable_sort(by_value.begin(), by_value.end(), [](const auto& a, const auto& b) {
    return a.first < b.first || (a.first == b.first && a.second.filename() < b.second.filename());
  });
  for (size_t i = 0; i < files->size(); ++i) (*files)[i] = by_value[i].second;
}

class FolderScanLoader : public ScanLoader {
 public:
  FolderScanLoader(ScanFileFormat format, bool keep_point_times)
      : format_(format), keep_point_times_(keep_point_times) {}
  LidarScan Load(const ScanInfo& info) const override {
    LidarScan scan;
    switch (format_) {
      case ScanFileFormat::kPcd:
        scan = ReadPcd(info.path);
        break;
      case ScanFileFormat::kPly:
        scan = ReadPly(info.path);
        break;
      case ScanFileFormat::kKittiBin:
        scan = ReadVelodyneBin(info.path);
        break;
    }
    scan.t_ns = info.t_ns;
    scan.t_start_ns = info.t_start_ns;
    scan.t_end_ns = info.t_end_ns;
    if (!keep_point_times_ && scan.has_point_times) {
      scan.has_point_times = false;
      for (LidarPoint& p : scan.points) p.dt_s = 0.0f;
    }
    return scan;
  }

 private:
  ScanFileFormat format_;
  bool keep_point_times_;
};

}  // namespace

const char* ScanFileFormatName(ScanFileFormat format) {
  switch (format) {
    case ScanFileFormat::kPcd:
      return "pcd";
    case ScanFileFormat::kPly:
      return "ply";
    case ScanFileFormat::kKittiBin:
      return "bin";
  }
  return "unknown";
}

std::vector<std::string> ListFilesWithExtension(const std::string& dir, const std::string& ext) {
  std::vector<fs::path> found;
  std::error_code ec;
  for (fs::directory_iterator it(dir, ec), end; !ec && it != end; it.increment(ec)) {
    if (it->path().extension() == ext && IsRegularFile(it->path())) found.push_back(it->path());
  }
  if (ec) throw InputError(dir, 0, "cannot list the folder: " + ec.message());
  SortScanFiles(&found);
  std::vector<std::string> out;
  out.reserve(found.size());
  for (const fs::path& p : found) out.push_back(p.string());
  return out;
}

ScanFolderListing ListScanFolder(const std::string& folder) {
  const fs::path root(folder);
  // The first subfolder holding scans, else the folder itself.
  std::vector<fs::path> candidates;
  for (const char* sub : kScanSubfolders) candidates.push_back(root / sub);
  candidates.push_back(root);
  for (const fs::path& dir : candidates) {
    std::error_code ec;
    if (!fs::is_directory(dir, ec)) continue;
    std::vector<fs::path> files[3];
    for (fs::directory_iterator it(dir, ec), end; !ec && it != end; it.increment(ec)) {
      const std::optional<ScanFileFormat> f = FormatOf(it->path());
      if (f && IsRegularFile(it->path())) files[static_cast<int>(*f)].push_back(it->path());
    }
    if (ec) throw InputError(dir.string(), 0, "cannot list the folder: " + ec.message());
    int formats = 0, which = 0;
    for (int k = 0; k < 3; ++k) {
      if (!files[k].empty()) {
        ++formats;
        which = k;
      }
    }
    if (formats == 0) continue;
    if (formats > 1) {
      throw InputError(dir.string(), 0,
                       "mixed scan formats (" + std::to_string(files[0].size()) + " .pcd, " +
                           std::to_string(files[1].size()) + " .ply, " +
                           std::to_string(files[2].size()) +
                           " .bin files); a scan folder holds one format");
    }
    ScanFolderListing out;
    out.scan_dir = dir.string();
    out.format = static_cast<ScanFileFormat>(which);
    SortScanFiles(&files[which]);
    for (const fs::path& p : files[which]) out.files.push_back(p.string());
    return out;
  }
  throw InputError(folder, 0,
                   "no scan files (.pcd, .ply or .bin) in the folder or in its Scans/, scans/ or "
                   "velodyne/ subfolder");
}

std::vector<int64_t> ReadScanTimes(const std::string& path, size_t expected,
                                   const std::string& for_what) {
  const std::vector<std::string> lines = kitti_detail::ReadLines(path);
  std::vector<int64_t> t;
  t.reserve(lines.size());
  for (size_t i = 0; i < lines.size(); ++i) {
    if (kitti_detail::IsBlank(lines[i])) continue;
    const int line = static_cast<int>(i) + 1;
    const std::vector<std::string_view> tok = kitti_detail::SplitWs(lines[i]);
    if (tok.size() != 1) {
      throw InputError(
          path, line,
          "expected one time [s] per line, found " + std::to_string(tok.size()) + " values");
    }
    const int64_t ti = ParseSecondsToNs(tok[0], path, line);
    if (!t.empty() && ti <= t.back()) {
      throw InputError(path, line,
                       "stamp " + std::string(tok[0]) + " s is not after the previous line's (" +
                           std::to_string(t.size()) + " stamps so far); stamps must increase");
    }
    t.push_back(ti);
  }
  if (t.size() != expected) {
    throw InputError(path, 0,
                     "has " + std::to_string(t.size()) + " stamps for " + std::to_string(expected) +
                         " " + for_what + "; one stamp per scan is needed");
  }
  return t;
}

std::shared_ptr<const ScanLoader> MakeScanLoader(ScanFileFormat format, bool keep_point_times) {
  return std::make_shared<FolderScanLoader>(format, keep_point_times);
}

SensorLog ReadScanFolder(const std::string& folder) {
  const ScanFolderListing listing = ListScanFolder(folder);
  std::vector<int64_t> t;
  fs::path times = fs::path(folder) / "times.txt";
  if (!IsRegularFile(times)) times = fs::path(listing.scan_dir) / "times.txt";
  if (IsRegularFile(times)) {
    t = ReadScanTimes(times.string(), listing.files.size(), "scans in " + listing.scan_dir);
  } else {
    t.reserve(listing.files.size());
    for (const std::string& f : listing.files) {
      const std::string stem = fs::path(f).stem().string();
      const std::optional<int64_t> ti = StampFromStem(stem, f);
      if (!ti) {
        throw InputError(f, 0,
                         "no times.txt in " + folder +
                             " and the file name is not a stamp (seconds, or nanoseconds when an "
                             "integer above 1e12)");
      }
      if (!t.empty() && *ti <= t.back()) {
        throw InputError(f, 0, "its stamp (from the file name) is not after the previous file's");
      }
      t.push_back(*ti);
    }
  }
  SensorLog log;
  log.source = folder;
  log.scans.reserve(listing.files.size());
  for (size_t i = 0; i < listing.files.size(); ++i) {
    ScanInfo s;
    s.t_ns = s.t_start_ns = s.t_end_ns = t[i];
    s.path = listing.files[i];
    s.index = i;
    log.scans.push_back(std::move(s));
  }
  log.loader = MakeScanLoader(listing.format, /*keep_point_times=*/false);
  return log;  // extrinsics: identity (the body frame is the lidar frame)
}

}  // namespace fusemap
