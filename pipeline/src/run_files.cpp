#include "fusemap/pipeline/run_files.h"

#include <unistd.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <set>

#include "fusemap/core/error.h"

namespace fusemap::pipeline {
namespace {

namespace fs = std::filesystem;

std::array<uint32_t, 256> CrcTable() {
  std::array<uint32_t, 256> t{};
  for (uint32_t n = 0; n < 256; ++n) {
    uint32_t c = n;
    for (int k = 0; k < 8; ++k) c = (c & 1u) ? 0xEDB88320u ^ (c >> 1) : c >> 1;
    t[n] = c;
  }
  return t;
}

// A manifest path that stays inside the folder: relative, no "..", no root.
bool IsInside(const fs::path& rel) {
  if (rel.empty() || rel.is_absolute() || rel.has_root_name()) return false;
  for (const fs::path& part : rel) {
    if (part == ".." || part == ".") return false;
  }
  return true;
}

}  // namespace

std::string NewRunId() {
  static std::atomic<int> counter{0};
  const std::time_t now = std::time(nullptr);
  std::tm utc{};
  gmtime_r(&now, &utc);
  char stamp[32];
  std::strftime(stamp, sizeof stamp, "%Y%m%dT%H%M%SZ", &utc);
  return std::string(stamp) + "-" + std::to_string(::getpid()) + "-" + std::to_string(++counter);
}

uint32_t FileCrc32(const std::string& path) {
  static const std::array<uint32_t, 256> table = CrcTable();
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path, 0, "cannot read the file");
  std::vector<char> buf(1 << 20);
  uint32_t c = 0xFFFFFFFFu;
  while (in) {
    in.read(buf.data(), static_cast<std::streamsize>(buf.size()));
    const std::streamsize n = in.gcount();
    for (std::streamsize i = 0; i < n; ++i) {
      c = table[(c ^ static_cast<unsigned char>(buf[static_cast<size_t>(i)])) & 0xFFu] ^ (c >> 8);
    }
  }
  if (in.bad()) throw InputError(path, 0, "read error");
  return c ^ 0xFFFFFFFFu;
}

std::vector<ManifestEntry> WriteManifest(const std::string& dir, const std::string& run_id) {
  std::vector<ManifestEntry> entries;
  const fs::path root(dir);
  for (const auto& e : fs::recursive_directory_iterator(root)) {
    if (!e.is_regular_file()) continue;
    const std::string rel = e.path().lexically_relative(root).generic_string();
    if (rel == kManifestName) continue;
    entries.push_back({rel, static_cast<uint64_t>(e.file_size()), FileCrc32(e.path().string())});
  }
  std::sort(entries.begin(), entries.end(),
            [](const ManifestEntry& a, const ManifestEntry& b) { return a.path < b.path; });
  nlohmann::json j;
  j["run_id"] = run_id;
  j["files"] = nlohmann::json::array();
  for (const ManifestEntry& m : entries) {
    j["files"].push_back({{"path", m.path}, {"bytes", m.bytes}, {"crc32", m.crc32}});
  }
  const fs::path path = root / kManifestName;
  std::ofstream out(path);
  out << j.dump(1) << "\n";
  out.close();
  if (!out) throw InputError(path.string(), 0, "cannot write the file");
  return entries;
}

bool RemovePreviousRun(const std::string& out_dir) {
  const fs::path root(out_dir);
  const fs::path manifest = root / kManifestName;
  std::ifstream in(manifest);
  if (!in) return false;
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(in);
  } catch (const nlohmann::json::exception&) {
    return false;  // not one of fusemap's: leave the folder as it is
  }
  if (!j.is_object() || !j.contains("files") || !j["files"].is_array()) return false;
  std::set<fs::path> parents;
  std::error_code ec;
  for (const auto& f : j["files"]) {
    if (!f.is_object() || !f.contains("path") || !f["path"].is_string()) continue;
    const fs::path rel = fs::path(f["path"].get<std::string>()).lexically_normal();
    if (!IsInside(rel)) continue;
    if (fs::is_directory(fs::symlink_status(root / rel, ec))) continue;  // only files
    fs::remove(root / rel, ec);
    for (fs::path p = rel.parent_path(); !p.empty(); p = p.parent_path()) parents.insert(p);
  }
  // Deepest first; a folder still holding something (a user's file) stays.
  for (auto it = parents.rbegin(); it != parents.rend(); ++it) {
    if (fs::is_directory(root / *it, ec) && fs::is_empty(root / *it, ec))
      fs::remove(root / *it, ec);
  }
  fs::remove(manifest, ec);
  return true;
}

}  // namespace fusemap::pipeline
