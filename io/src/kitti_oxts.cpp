#include "fusemap/io/kitti_oxts.h"

#include <GeographicLib/LocalCartesian.hpp>
#include <algorithm>
#include <array>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <exception>
#include <filesystem>
#include <mutex>
#include <thread>

#include "fusemap/core/error.h"
#include "fusemap/io/kitti_time.h"
#include "kitti_text.h"

namespace fusemap {
namespace fs = std::filesystem;

namespace {

constexpr std::array<const char*, kOxtsFields> kFieldNames = {
    "lat",          "lon",     "alt",     "roll",    "pitch",   "yaw",    "vn", "ve",
    "vf",           "vl",      "vu",      "ax",      "ay",      "az",     "af", "al",
    "au",           "wx",      "wy",      "wz",      "wf",      "wl",     "wu", "pos_accuracy",
    "vel_accuracy", "navstat", "numsats", "posmode", "velmode", "orimode"};

int ToInt(double v, const std::string& file, int line, const char* what) {
  if (v != std::round(v) || std::abs(v) > 1e6) {
    throw InputError(file, line,
                     std::string(what) + ": expected an integer, found " + std::to_string(v));
  }
  return static_cast<int>(v);
}

void CheckDataFormat(const std::string& path) {
  const std::vector<std::string> lines = kitti_detail::ReadLines(path);
  size_t k = 0;
  for (size_t i = 0; i < lines.size(); ++i) {
    if (kitti_detail::IsBlank(lines[i]) || kitti_detail::SplitWs(lines[i])[0].front() == '#')
      continue;
    const int line = static_cast<int>(i) + 1;
    const size_t colon = lines[i].find(':');
    const std::vector<std::string_view> tok =
        kitti_detail::SplitWs(std::string_view(lines[i]).substr(0, colon));
    const std::string name = tok.empty() ? std::string() : std::string(tok[0]);
    if (k >= kFieldNames.size()) {
      throw InputError(path, line, "more than 30 fields described (extra '" + name + "')");
    }
    const bool ok = name == kFieldNames[k] || (k == 13 && name == "ay");  // KITTI's own typo
    if (colon == std::string::npos || !ok) {
      throw InputError(path, line,
                       "field " + std::to_string(k + 1) + " is '" + name + "', expected '" +
                           kFieldNames[k] + "' (KITTI OXTS layout)");
    }
    ++k;
  }
  if (k != kFieldNames.size()) {
    throw InputError(path, 0, "describes " + std::to_string(k) + " fields, expected 30");
  }
}

}  // namespace

OxtsPacket ParseOxtsLine(std::string_view text, const std::string& file, int line) {
  const std::vector<std::string_view> tok = kitti_detail::SplitWs(text);
  if (tok.size() != kOxtsFields) {
    throw InputError(file, line,
                     "OXTS packet has " + std::to_string(tok.size()) + " fields, expected 30");
  }
  double v[kOxtsFields];
  for (int i = 0; i < kOxtsFields; ++i) {
    v[i] = kitti_detail::ParseDouble(tok[i], file, line,
                                     std::string("field '") + kFieldNames[i] + "'");
  }
  OxtsPacket p;
  double* dst[25] = {&p.lat, &p.lon, &p.alt,          &p.roll,        &p.pitch, &p.yaw, &p.vn,
                     &p.ve,  &p.vf,  &p.vl,           &p.vu,          &p.ax,    &p.ay,  &p.az,
                     &p.af,  &p.al,  &p.au,           &p.wx,          &p.wy,    &p.wz,  &p.wf,
                     &p.wl,  &p.wu,  &p.pos_accuracy, &p.vel_accuracy};
  for (int i = 0; i < 25; ++i) *dst[i] = v[i];
  // The poles are refused too: the devkit's Mercator projection is infinite at lat -90.
  if (std::abs(p.lat) >= 90.0 || std::abs(p.lon) > 180.0) {
    throw InputError(
        file, line,
        "latitude/longitude out of range: " + std::to_string(p.lat) + ", " + std::to_string(p.lon));
  }
  if (p.pos_accuracy < 0.0) {
    throw InputError(file, line, "negative pos_accuracy " + std::to_string(p.pos_accuracy));
  }
  p.navstat = ToInt(v[25], file, line, "navstat");
  p.numsats = ToInt(v[26], file, line, "numsats");
  p.posmode = ToInt(v[27], file, line, "posmode");
  p.velmode = ToInt(v[28], file, line, "velmode");
  p.orimode = ToInt(v[29], file, line, "orimode");
  return p;
}

std::vector<OxtsPacket> ReadOxts(const std::string& oxts_dir) {
  const fs::path dir(oxts_dir);
  if (!fs::is_directory(dir)) throw InputError(oxts_dir, 0, "OXTS folder not found");
  const fs::path data = dir / "data";
  if (!fs::is_directory(data)) throw InputError(data.string(), 0, "OXTS data folder not found");
  if (fs::exists(dir / "dataformat.txt")) CheckDataFormat((dir / "dataformat.txt").string());
  const std::string ts_path = (dir / "timestamps.txt").string();
  const std::vector<int64_t> stamps = ReadKittiTimestamps(ts_path);

  size_t n_files = 0;
  for (const auto& e : fs::directory_iterator(data)) {
    if (e.path().extension() == ".txt") ++n_files;
  }
  if (n_files != stamps.size()) {
    throw InputError(ts_path, 0,
                     "has " + std::to_string(stamps.size()) + " stamps but " + data.string() +
                         " holds " + std::to_string(n_files) + " packet files");
  }

  // One small file per packet (459,431 of them for a 100 Hz, 77-minute drive): several readers
  // keep the disk busy while the others parse. Every file is read; the error reported is that of
  // the first bad file in order, as a single reader would report it.
  std::vector<OxtsPacket> packets(stamps.size());
  constexpr size_t kChunk = 256;
  std::atomic<size_t> next_chunk{0};
  std::mutex error_mutex;
  size_t error_at = stamps.size();
  std::exception_ptr error;
  auto read_chunks = [&] {
    char name[32];
    for (size_t begin; (begin = kChunk * next_chunk.fetch_add(1)) < stamps.size();) {
      for (size_t k = begin; k < std::min(begin + kChunk, stamps.size()); ++k) {
        try {
          std::snprintf(name, sizeof(name), "%010zu.txt", k);
          const std::string file = (data / name).string();
          const std::vector<std::string> lines = kitti_detail::ReadLines(file);
          int found = 0;
          for (size_t i = 0; i < lines.size(); ++i) {
            if (kitti_detail::IsBlank(lines[i])) continue;
            const int line = static_cast<int>(i) + 1;
            if (found) throw InputError(file, line, "more than one OXTS packet in the file");
            packets[k] = ParseOxtsLine(lines[i], file, line);
            packets[k].t_ns = stamps[k];
            found = line;
          }
          if (!found) throw InputError(file, 1, "empty OXTS packet file");
        } catch (...) {
          std::lock_guard<std::mutex> lock(error_mutex);
          if (k < error_at) {
            error_at = k;
            error = std::current_exception();
          }
        }
      }
    }
  };
  const size_t readers = std::min<size_t>(4, 1 + stamps.size() / kChunk);
  std::vector<std::thread> threads;
  for (size_t t = 1; t < readers; ++t) threads.emplace_back(read_chunks);
  read_chunks();
  for (std::thread& t : threads) t.join();
  if (error) std::rethrow_exception(error);
  return packets;
}

Eigen::Quaterniond OxtsAttitude(const OxtsPacket& p) {
  // dataformat.txt: roll positive = left side up (about x), pitch positive = front down (about y),
  // yaw 0 = east, counter-clockwise positive (about z): R_n_b = Rz(yaw) Ry(pitch) Rx(roll).
  using Eigen::AngleAxisd;
  using Eigen::Vector3d;
  return Eigen::Quaterniond(AngleAxisd(p.yaw, Vector3d::UnitZ()) *
                            AngleAxisd(p.pitch, Vector3d::UnitY()) *
                            AngleAxisd(p.roll, Vector3d::UnitX()))
      .normalized();
}

std::vector<StampedPose> OxtsPosesEnu(const std::vector<OxtsPacket>& packets, double lat0_deg,
                                      double lon0_deg, double alt0_m) {
  const GeographicLib::LocalCartesian enu(lat0_deg, lon0_deg, alt0_m);
  std::vector<StampedPose> poses;
  poses.reserve(packets.size());
  std::vector<double> M(9);
  for (const OxtsPacket& pk : packets) {
    StampedPose s;
    s.t_ns = pk.t_ns;
    enu.Forward(pk.lat, pk.lon, pk.alt, s.p.x(), s.p.y(), s.p.z(), M);
    // M maps vectors from the packet's own ENU frame into the origin's (row-major).
    const Eigen::Matrix3d R_w_n =
        Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>(M.data());
    s.q = (Eigen::Quaterniond(R_w_n) * OxtsAttitude(pk)).normalized();
    poses.push_back(s);
  }
  return poses;
}

std::vector<StampedPose> OxtsPosesEnu(const std::vector<OxtsPacket>& packets) {
  if (packets.empty()) return {};
  return OxtsPosesEnu(packets, packets[0].lat, packets[0].lon, packets[0].alt);
}

std::vector<StampedPose> OxtsPosesKittiMercator(const std::vector<OxtsPacket>& packets) {
  if (packets.empty()) return {};
  constexpr double kEarthRadius = 6378137.0;  // the devkit's value
  constexpr double kDeg = M_PI / 180.0;
  const double scale = std::cos(packets[0].lat * kDeg);
  const auto project = [&](const OxtsPacket& p) {
    return Eigen::Vector3d(scale * kEarthRadius * p.lon * kDeg,
                           scale * kEarthRadius * std::log(std::tan((90.0 + p.lat) * kDeg / 2.0)),
                           p.alt);
  };
  const Eigen::Vector3d origin = project(packets[0]);
  std::vector<StampedPose> poses(packets.size());
  for (size_t k = 0; k < packets.size(); ++k) {
    poses[k].t_ns = packets[k].t_ns;
    poses[k].p = project(packets[k]) - origin;
    poses[k].q = OxtsAttitude(packets[k]);
  }
  return poses;
}

}  // namespace fusemap
