#include "fusemap/frontend/keyframe_store.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <memory>
#include <string>
#include <system_error>

#include "fusemap/core/error.h"
#include "fusemap/frontend/voxel.h"

namespace fusemap::frontend {
namespace {

namespace fs = std::filesystem;
constexpr char kMagic[4] = {'F', 'M', 'K', 'C'};
constexpr uint32_t kVersion = 1;
constexpr size_t kHeaderBytes = 16;
constexpr size_t kRecordBytes = 4 * sizeof(float);

}  // namespace

KeyFrameCloudStore::KeyFrameCloudStore(const KeyFrameStoreOptions& options) : options_(options) {
  if (!(options.voxel >= 0.0) || !std::isfinite(options.voxel)) {
    throw ConfigError("keyframe_store.voxel", "must be >= 0, got " + std::to_string(options.voxel));
  }
  if (options.scratch_dir.empty()) return;
  const fs::path dir(options.scratch_dir);
  std::error_code ec;
  const bool existed = fs::is_directory(dir, ec);
  if (!existed) {
    fs::create_directories(dir, ec);
    if (ec || !fs::is_directory(dir)) {
      throw InputError(options.scratch_dir, 0,
                       "cannot create the key-frame scratch folder" +
                           (ec ? ": " + ec.message() : std::string()));
    }
    created_dir_ = true;
  }
  const fs::path probe = dir / ".write_test";
  {
    std::ofstream out(probe, std::ios::binary);
    out << "x";
    out.close();
    if (!out) {
      throw InputError(options.scratch_dir, 0, "the key-frame scratch folder is not writable");
    }
  }
  fs::remove(probe, ec);
}

KeyFrameCloudStore::~KeyFrameCloudStore() {
  if (!options_.remove_files || options_.scratch_dir.empty()) return;
  std::error_code ec;
  for (const auto& [id, f] : frames_) {
    if (f.on_disk) fs::remove(FilePath(id), ec);
  }
  if (created_dir_) fs::remove(options_.scratch_dir, ec);  // only when empty
}

std::string KeyFrameCloudStore::FilePath(int id) const {
  char name[32];
  std::snprintf(name, sizeof(name), "kf_%08d.bin", id);
  return (fs::path(options_.scratch_dir) / name).string();
}

KeyFrameCloudStore::Frame& KeyFrameCloudStore::At(int id) {
  auto it = frames_.find(id);
  if (it == frames_.end()) {
    throw Error("KeyFrameCloudStore: no cloud for key frame " + std::to_string(id));
  }
  return it->second;
}

const KeyFrameCloudStore::Frame& KeyFrameCloudStore::At(int id) const {
  auto it = frames_.find(id);
  if (it == frames_.end()) {
    throw Error("KeyFrameCloudStore: no cloud for key frame " + std::to_string(id));
  }
  return it->second;
}

void KeyFrameCloudStore::Put(int id, const std::vector<LidarPoint>& points_l) {
  CloudPoints points(points_l.size());
  for (size_t i = 0; i < points.size(); ++i) {
    points[i] = {points_l[i].x, points_l[i].y, points_l[i].z, points_l[i].intensity};
  }
  Put(id, std::move(points));
}

void KeyFrameCloudStore::Put(int id, CloudPoints&& points_l) {
  if (frames_.count(id)) {
    throw Error("KeyFrameCloudStore: key frame " + std::to_string(id) + " is already stored");
  }
  CloudPoints points = std::move(points_l);
  if (options_.voxel > 0.0) {
    // Kept indices ascend: the compaction only moves records towards the front.
    const std::vector<uint32_t> keep = VoxelDownsampleIndices(points, options_.voxel);
    for (size_t j = 0; j < keep.size(); ++j) points[j] = points[keep[j]];
    points.resize(keep.size());
  }
  Frame f;
  for (const CloudPoint& p : points) f.bounds.extend(Eigen::Vector3f(p.x, p.y, p.z));
  f.points = points.size();
  Frame& g = frames_.emplace(id, std::move(f)).first->second;
  ++stats_.frames;
  stats_.points += g.points;
  MakeResident(id, g, std::move(points));
  Enforce(id);
}

void KeyFrameCloudStore::Touch(int id, Frame& f) {
  lru_.erase(f.lru);
  lru_.push_front(id);
  f.lru = lru_.begin();
}

void KeyFrameCloudStore::MakeResident(int id, Frame& f, CloudPoints points) {
  points.shrink_to_fit();  // a no-op for the odometry's clouds, made without slack
  f.records = std::make_shared<const CloudPoints>(std::move(points));
  f.resident = true;
  lru_.push_front(id);
  f.lru = lru_.begin();
  ++stats_.resident_frames;
  stats_.resident_bytes += f.points * kRecordBytes;
  stats_.peak_resident_bytes = std::max(stats_.peak_resident_bytes, stats_.resident_bytes);
}

// Evicts least recently used clouds (never `keep_id`) until the budget holds.
void KeyFrameCloudStore::Enforce(int keep_id) {
  if (options_.scratch_dir.empty()) return;
  while (stats_.resident_bytes > options_.memory_budget_bytes && !lru_.empty()) {
    const int victim = lru_.back();
    if (victim == keep_id) {
      if (lru_.size() == 1) break;
      // The newest cloud alone is over the budget: keep it, evict the others first.
      lru_.pop_back();
      lru_.push_front(victim);
      At(victim).lru = lru_.begin();
      continue;
    }
    Frame& f = At(victim);
    if (!f.on_disk) Spill(victim, f);
    lru_.pop_back();
    f.resident = false;
    stats_.resident_bytes -= f.points * kRecordBytes;
    --stats_.resident_frames;
    f.records.reset();  // freed here unless a reader still holds it
  }
}

void KeyFrameCloudStore::Spill(int id, Frame& f) {
  const std::string path = FilePath(id);
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  if (!out) throw InputError(path, 0, "cannot open the key-frame scratch file for writing");
  const uint64_t n = f.points;
  out.write(kMagic, 4);
  out.write(reinterpret_cast<const char*>(&kVersion), sizeof(kVersion));
  out.write(reinterpret_cast<const char*>(&n), sizeof(n));
  out.write(reinterpret_cast<const char*>(f.records->data()),
            static_cast<std::streamsize>(f.points * kRecordBytes));
  out.close();
  if (!out) throw InputError(path, 0, "writing the key-frame scratch file failed (disk full?)");
  f.on_disk = true;
  ++stats_.spilled_frames;
  stats_.bytes_written += kHeaderBytes + f.points * kRecordBytes;
}

CloudPoints KeyFrameCloudStore::ReadFile(int id) const {
  const std::string path = FilePath(id);
  std::ifstream in(path, std::ios::binary | std::ios::ate);
  if (!in) throw InputError(path, 0, "key-frame scratch file is missing or unreadable");
  const auto size = static_cast<size_t>(in.tellg());
  in.seekg(0);
  char head[kHeaderBytes] = {};
  if (size < kHeaderBytes || !in.read(head, kHeaderBytes)) {
    throw InputError(path, 0,
                     "key-frame scratch file truncated: " + std::to_string(size) +
                         " bytes, shorter than its 16-byte header");
  }
  uint32_t version = 0;
  uint64_t n = 0;
  std::memcpy(&version, head + 4, sizeof(version));
  std::memcpy(&n, head + 8, sizeof(n));
  if (std::memcmp(head, kMagic, 4) != 0 || version != kVersion) {
    throw InputError(path, 0, "not a key-frame scratch file (magic FMKC, version 1 expected)");
  }
  const size_t expected = kHeaderBytes + static_cast<size_t>(n) * kRecordBytes;
  if (size != expected) {
    throw InputError(
        path, 0,
        "key-frame scratch file " + std::string(size < expected ? "truncated" : "too long") +
            ": header declares " + std::to_string(n) + " points (" + std::to_string(expected) +
            " bytes), the file has " + std::to_string(size) + " bytes");
  }
  CloudPoints points(static_cast<size_t>(n));
  if (!in.read(reinterpret_cast<char*>(points.data()),
               static_cast<std::streamsize>(points.size() * kRecordBytes))) {
    throw InputError(path, 0, "reading the key-frame scratch file failed");
  }
  return points;
}

SharedCloud KeyFrameCloudStore::Points(int id) {
  Frame& f = At(id);
  if (f.resident) {
    Touch(id, f);
    return f.records;
  }
  CloudPoints points = ReadFile(id);
  if (points.size() != f.points) {
    throw InputError(FilePath(id), 0,
                     "key-frame scratch file holds " + std::to_string(points.size()) + " points, " +
                         std::to_string(f.points) + " were stored");
  }
  ++stats_.loads;
  MakeResident(id, f, std::move(points));
  Enforce(id);  // never evicts `id` itself
  return f.records;
}

std::vector<LidarPoint> KeyFrameCloudStore::Get(int id) {
  const SharedCloud points = Points(id);
  std::vector<LidarPoint> out(points->size());
  for (size_t i = 0; i < out.size(); ++i) {
    const CloudPoint& p = (*points)[i];
    out[i].x = p.x;
    out[i].y = p.y;
    out[i].z = p.z;
    out[i].intensity = p.intensity;
  }
  return out;
}

std::vector<Eigen::Vector3d> KeyFrameCloudStore::GetXyz(int id) {
  const SharedCloud points = Points(id);
  std::vector<Eigen::Vector3d> out(points->size());
  for (size_t i = 0; i < out.size(); ++i) out[i] = (*points)[i].xyz();
  return out;
}

const Eigen::AlignedBox3f& KeyFrameCloudStore::Bounds(int id) const { return At(id).bounds; }

size_t KeyFrameCloudStore::NumPoints(int id) const { return At(id).points; }

std::vector<int> KeyFrameCloudStore::Ids() const {
  std::vector<int> ids;
  ids.reserve(frames_.size());
  for (const auto& kv : frames_) ids.push_back(kv.first);
  std::sort(ids.begin(), ids.end());
  return ids;
}

}  // namespace fusemap::frontend
