#include "fusemap/sim/pose_file.h"

#include <GeographicLib/LocalCartesian.hpp>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "fusemap/core/error.h"
#include "fusemap/sim/simulate.h"

namespace fusemap::sim {
namespace {

namespace fs = std::filesystem;

struct Stamped {
  double t;
  SE3 T;
  int line;
};

std::vector<double> ParseNumbers(const std::string& text, const std::string& file, int line,
                                 size_t expected) {
  std::istringstream is(text);
  std::vector<double> v;
  std::string tok;
  while (is >> tok) {
    char* end = nullptr;
    const double x = std::strtod(tok.c_str(), &end);
    if (end == tok.c_str() || *end != '\0' || !std::isfinite(x)) {
      throw InputError(file, line, "cannot read '" + tok + "' as a number");
    }
    v.push_back(x);
  }
  if (expected && v.size() != expected) {
    throw InputError(
        file, line,
        "expected " + std::to_string(expected) + " numbers, got " + std::to_string(v.size()));
  }
  return v;
}

std::ifstream Open(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw InputError(path, 0, "cannot open the trajectory file");
  return in;
}

bool Skip(const std::string& line) {
  const size_t k = line.find_first_not_of(" \t\r");
  return k == std::string::npos || line[k] == '#';
}

std::vector<Stamped> ReadTum(const std::string& path) {
  std::ifstream in = Open(path);
  std::vector<Stamped> out;
  std::string line;
  for (int n = 1; std::getline(in, line); ++n) {
    if (Skip(line)) continue;
    const std::vector<double> v = ParseNumbers(line, path, n, 8);
    const Eigen::Quaterniond q(v[7], v[4], v[5], v[6]);
    if (std::abs(q.norm() - 1.0) > 1e-2) throw InputError(path, n, "quaternion is not unit length");
    out.push_back({v[0], SE3(q.normalized(), Eigen::Vector3d(v[1], v[2], v[3])), n});
  }
  return out;
}

Eigen::Matrix4d Mat34(const std::vector<double>& v, size_t off) {
  Eigen::Matrix4d T = Eigen::Matrix4d::Identity();
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 4; ++c) T(r, c) = v[off + static_cast<size_t>(4 * r + c)];
  }
  return T;
}

std::vector<Stamped> ReadKittiPoses(const FileTrajectoryConfig& c, const SE3& T_b_l) {
  const fs::path poses(c.file);
  const fs::path seq = poses.parent_path().parent_path() / "sequences" / poses.stem();
  const std::string times = c.times.empty() ? (seq / "times.txt").string() : c.times;
  const std::string calib = c.calib.empty() ? (seq / "calib.txt").string() : c.calib;
  SE3 T_c_l;
  bool have_tr = false;
  {
    std::ifstream in = Open(calib);
    std::string line;
    for (int n = 1; std::getline(in, line); ++n) {
      if (line.rfind("Tr:", 0) != 0) continue;
      T_c_l = SE3::FromMatrix(Mat34(ParseNumbers(line.substr(3), calib, n, 12), 0));
      have_tr = true;
    }
    if (!have_tr) throw InputError(calib, 0, "no 'Tr:' line (velodyne -> cam0)");
  }
  std::vector<double> t;
  {
    std::ifstream in = Open(times);
    std::string line;
    for (int n = 1; std::getline(in, line); ++n) {
      if (Skip(line)) continue;
      t.push_back(ParseNumbers(line, times, n, 1)[0]);
    }
  }
  const SE3 T_c_b = T_c_l * T_b_l.Inverse();
  std::ifstream in = Open(c.file);
  std::vector<Stamped> out;
  std::string line;
  for (int n = 1; std::getline(in, line); ++n) {
    if (Skip(line)) continue;
    if (out.size() >= t.size()) {
      throw InputError(c.file, n, "more poses than stamps in " + times);
    }
    const SE3 P = SE3::FromMatrix(Mat34(ParseNumbers(line, c.file, n, 12), 0));
    out.push_back({t[out.size()], T_c_b.Inverse() * P * T_c_b, n});
  }
  return out;
}

// "YYYY-MM-DD HH:MM:SS.fffffffff" -> epoch seconds.
double ParseKittiStamp(const std::string& s, const std::string& file, int line) {
  int Y, M, D, h, m;
  double sec;
  if (std::sscanf(s.c_str(), "%d-%d-%d %d:%d:%lf", &Y, &M, &D, &h, &m, &sec) != 6) {
    throw InputError(file, line, "cannot read the stamp '" + s + "'");
  }
  char date[16];
  std::snprintf(date, sizeof(date), "%04d_%02d_%02d", Y, M, D);
  return static_cast<double>(EpochSecondsOfDate(date)) + h * 3600.0 + m * 60.0 + sec;
}

std::vector<Stamped> ReadOxts(const std::string& path) {
  fs::path dir(path);
  if (fs::exists(dir / "oxts")) dir /= "oxts";
  const std::string stamps = (dir / "timestamps.txt").string();
  std::ifstream in = Open(stamps);
  std::vector<Stamped> out;
  std::string line;
  std::unique_ptr<GeographicLib::LocalCartesian> enu;
  for (int n = 1; std::getline(in, line); ++n) {
    if (Skip(line)) continue;
    const double t = ParseKittiStamp(line, stamps, n);
    char name[32];
    std::snprintf(name, sizeof(name), "%010zu.txt", out.size());
    const std::string packet = (dir / "data" / name).string();
    std::ifstream pin = Open(packet);
    std::string text;
    std::getline(pin, text);
    const std::vector<double> v = ParseNumbers(text, packet, 1, 30);
    if (!enu) enu = std::make_unique<GeographicLib::LocalCartesian>(v[0], v[1], v[2]);
    double x, y, z;
    enu->Forward(v[0], v[1], v[2], x, y, z);
    out.push_back({t, SE3(QuatFromRpy(v[3], v[4], v[5]), Eigen::Vector3d(x, y, z)), 1});
  }
  return out;
}

}  // namespace

std::vector<MotionSample> ReadTrajectoryFile(const FileTrajectoryConfig& c, const SE3& T_b_l) {
  std::vector<Stamped> poses;
  if (c.format == "tum") {
    poses = ReadTum(c.file);
  } else if (c.format == "kitti-poses") {
    poses = ReadKittiPoses(c, T_b_l);
  } else if (c.format == "oxts") {
    poses = ReadOxts(c.file);
  } else {
    throw ConfigError("trajectory.format",
                      "must be tum, kitti-poses or oxts, got '" + c.format + "'");
  }
  if (poses.size() < 4) {
    throw InputError(c.file, 0, "needs at least 4 poses, got " + std::to_string(poses.size()));
  }
  std::vector<MotionSample> out;
  const double t0 = poses.front().t;
  const Eigen::Vector3d p0 = poses.front().T.p;
  for (size_t k = 0; k < poses.size(); ++k) {
    const Stamped& s = poses[k];
    if (k > 0 && !(s.t > poses[k - 1].t)) {
      throw InputError(c.file, s.line,
                       "time does not increase (" + std::to_string(s.t) + " s after " +
                           std::to_string(poses[k - 1].t) + " s)");
    }
    if (c.max_duration_s > 0.0 && s.t - t0 > c.max_duration_s) break;
    MotionSample m;
    m.t = s.t - t0;
    m.p = s.T.p - p0;
    const Eigen::Vector3d rpy = RpyFromQuat(s.T.q);
    m.roll = rpy.x();
    m.pitch = rpy.y();
    m.yaw = rpy.z();
    if (!out.empty()) {
      while (m.yaw - out.back().yaw > M_PI) m.yaw -= 2.0 * M_PI;
      while (m.yaw - out.back().yaw < -M_PI) m.yaw += 2.0 * M_PI;
    }
    out.push_back(m);
  }
  if (out.size() < 4) throw InputError(c.file, 0, "fewer than 4 poses within max_duration_s");
  return out;
}

}  // namespace fusemap::sim
