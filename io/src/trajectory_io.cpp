#include "fusemap/io/trajectory_io.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>
#include <string_view>

#include "fusemap/core/conventions.h"
#include "fusemap/core/error.h"
#include "fusemap/core/unit_quaternion.h"

namespace fusemap {
namespace {

constexpr size_t kTumColumns = 8;
constexpr size_t kKittiColumns = 12;

std::string_view Trim(std::string_view s) {
  const auto b = s.find_first_not_of(" \t\r\n");
  if (b == std::string_view::npos) return {};
  const auto e = s.find_last_not_of(" \t\r\n");
  return s.substr(b, e - b + 1);
}

/// Tokens separated by blanks, tabs or commas.
std::vector<std::string_view> Split(std::string_view line) {
  std::vector<std::string_view> out;
  size_t i = 0;
  while (i < line.size()) {
    while (i < line.size() && (line[i] == ' ' || line[i] == '\t' || line[i] == ',')) ++i;
    const size_t b = i;
    while (i < line.size() && line[i] != ' ' && line[i] != '\t' && line[i] != ',') ++i;
    if (i > b) out.push_back(line.substr(b, i - b));
  }
  return out;
}

double ParseNumber(std::string_view tok, const std::string& file, int line, size_t column) {
  double v = 0.0;
  const char* first = tok.data();
  if (!tok.empty() && tok.front() == '+') ++first;  // from_chars rejects a leading '+'
  const auto [ptr, ec] = std::from_chars(first, tok.data() + tok.size(), v);
  if (ec != std::errc() || ptr != tok.data() + tok.size()) {
    throw InputError(
        file, line,
        "value " + std::to_string(column + 1) + " '" + std::string(tok) + "' is not a number");
  }
  if (!std::isfinite(v)) {
    throw InputError(
        file, line,
        "value " + std::to_string(column + 1) + " is not finite ('" + std::string(tok) + "')");
  }
  return v;
}

/// A stamp in seconds to nanoseconds. Plain decimals ("1311868164.363181") are converted exactly;
/// other spellings (exponents) go through double.
int64_t ParseStampNs(std::string_view tok, const std::string& file, int line) {
  std::string_view s = tok;
  bool negative = false;
  if (!s.empty() && (s.front() == '-' || s.front() == '+')) {
    negative = s.front() == '-';
    s.remove_prefix(1);
  }
  const size_t dot = s.find('.');
  const std::string_view int_part = s.substr(0, dot);
  const std::string_view frac_part =
      dot == std::string_view::npos ? std::string_view{} : s.substr(dot + 1);
  auto all_digits = [](std::string_view d) {
    for (char c : d) {
      if (c < '0' || c > '9') return false;
    }
    return true;
  };
  if (int_part.empty() || int_part.size() > 10 || !all_digits(int_part) || !all_digits(frac_part)) {
    const double t_s = ParseNumber(tok, file, line, 0);
    if (std::abs(t_s) > 9.2e9)
      throw InputError(file, line, "stamp '" + std::string(tok) + "' out of range");
    return SecToNs(t_s);
  }
  int64_t sec = 0;
  for (char c : int_part) sec = sec * 10 + (c - '0');
  // Ten digits reach 9999999999 s, past int64 nanoseconds: the same bound as for exponents.
  if (sec > 9200000000) {
    throw InputError(file, line, "stamp '" + std::string(tok) + "' out of range");
  }
  int64_t frac_ns = 0;
  for (size_t k = 0; k < 9; ++k)
    frac_ns = frac_ns * 10 + (k < frac_part.size() ? frac_part[k] - '0' : 0);
  if (frac_part.size() > 9 && frac_part[9] >= '5') ++frac_ns;  // round half up at 1 ns
  const int64_t ns = sec * 1000000000 + frac_ns;
  return negative ? -ns : ns;
}

/// Positions beyond kMaxPositionM (well past any Earth-centred coordinate) are no trajectory: their
/// squares and differences overflow in the evaluation.
constexpr double kMaxPositionM = 1e9;

void CheckPosition(double x, double y, double z, const std::string& file, int line) {
  const double m = std::max({std::abs(x), std::abs(y), std::abs(z)});
  if (m > kMaxPositionM) {
    char text[120];
    std::snprintf(text, sizeof text, "position component %.6g m is beyond +-%g m", m,
                  kMaxPositionM);
    throw InputError(file, line, text);
  }
}

struct DataLine {
  int number = 0;  // 1-based line number
  std::vector<std::string_view> tokens;
};

/// Opens the file and hands every non-blank, non-comment line to `f`.
template <typename F>
void ForEachDataLine(const std::string& path, F&& f) {
  std::error_code ec;
  if (!std::filesystem::exists(path, ec))
    throw InputError(path, 0, "trajectory file does not exist");
  if (!std::filesystem::is_regular_file(path, ec)) throw InputError(path, 0, "not a regular file");
  std::ifstream in(path);
  if (!in) throw InputError(path, 0, "cannot open trajectory file");
  std::string text;
  int number = 0;
  while (std::getline(in, text)) {
    ++number;
    const std::string_view line = Trim(text);
    if (line.empty() || line.front() == '#') continue;
    if (!f(DataLine{number, Split(line)})) break;
  }
}

void CheckColumns(const DataLine& l, size_t expected, const std::string& path, const char* what) {
  if (l.tokens.size() == expected) return;
  std::string hint;
  if (expected == kTumColumns && l.tokens.size() == kKittiColumns)
    hint = " (looks like a KITTI pose line)";
  if (expected == kKittiColumns && l.tokens.size() == kTumColumns)
    hint = " (looks like a TUM line)";
  throw InputError(path, l.number,
                   std::string("expected ") + std::to_string(expected) + " values (" + what +
                       "), found " + std::to_string(l.tokens.size()) + hint);
}

/// 17 significant digits: a double survives the round trip through text.
void AppendG17(std::string& s, double v) {
  char buf[40];
  std::snprintf(buf, sizeof buf, " %.17g", v);
  s += buf;
}

std::unique_ptr<std::FILE, int (*)(std::FILE*)> OpenForWrite(const std::string& path) {
  std::unique_ptr<std::FILE, int (*)(std::FILE*)> fp(std::fopen(path.c_str(), "w"), &std::fclose);
  if (!fp) throw InputError(path, 0, "cannot open trajectory file for writing");
  return fp;
}

void Finish(std::unique_ptr<std::FILE, int (*)(std::FILE*)> fp, const std::string& path) {
  const bool write_error = std::ferror(fp.get()) != 0;
  if (std::fclose(fp.release()) != 0 || write_error) {
    throw InputError(path, 0, "writing the trajectory file failed");
  }
}

}  // namespace

const char* TrajectoryFormatName(TrajectoryFormat format) {
  return format == TrajectoryFormat::kTum ? "tum" : "kitti";
}

TrajectoryFormat TrajectoryFormatFromName(const std::string& name, const std::string& field) {
  if (name == "tum") return TrajectoryFormat::kTum;
  if (name == "kitti") return TrajectoryFormat::kKitti;
  throw ConfigError(field, "unknown trajectory format '" + name + "' (expected tum or kitti)");
}

Trajectory ReadTumTrajectory(const std::string& path) {
  Trajectory traj;
  traj.source = path;
  int previous_line = 0;
  ForEachDataLine(path, [&](const DataLine& l) {
    CheckColumns(l, kTumColumns, path, "TUM: t x y z qx qy qz qw");
    const int64_t t_ns = ParseStampNs(l.tokens[0], path, l.number);
    double v[kTumColumns];
    for (size_t k = 1; k < kTumColumns; ++k) v[k] = ParseNumber(l.tokens[k], path, l.number, k);
    if (!traj.t_ns.empty() && t_ns < traj.t_ns.back()) {
      throw InputError(path, l.number,
                       "stamp " + std::string(l.tokens[0]) + " is before the stamp of line " +
                           std::to_string(previous_line) + " (stamps must not decrease)");
    }
    // File order x y z w.
    const Eigen::Quaterniond q = UnitQuaternionFromFile(v[7], v[4], v[5], v[6], path, l.number);
    CheckPosition(v[1], v[2], v[3], path, l.number);
    Eigen::Matrix4d T = Eigen::Matrix4d::Identity();
    T.topLeftCorner<3, 3>() = q.toRotationMatrix();
    T.topRightCorner<3, 1>() = Eigen::Vector3d(v[1], v[2], v[3]);
    traj.t_ns.push_back(t_ns);
    traj.T_w_b.push_back(T);
    previous_line = l.number;
    return true;
  });
  if (traj.empty()) throw InputError(path, 0, "no poses in the trajectory file");
  return traj;
}

Trajectory ReadKittiTrajectory(const std::string& path) {
  Trajectory traj;
  traj.source = path;
  ForEachDataLine(path, [&](const DataLine& l) {
    CheckColumns(l, kKittiColumns, path, "KITTI: row-major 3x4 pose");
    Eigen::Matrix4d T = Eigen::Matrix4d::Identity();
    for (size_t k = 0; k < kKittiColumns; ++k) {
      T(static_cast<Eigen::Index>(k / 4), static_cast<Eigen::Index>(k % 4)) =
          ParseNumber(l.tokens[k], path, l.number, k);
    }
    CheckPosition(T(0, 3), T(1, 3), T(2, 3), path, l.number);
    const Eigen::Matrix3d R = T.topLeftCorner<3, 3>();
    const double orth = (R.transpose() * R - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff();
    if (orth > 1e-2 || R.determinant() < 0.0) {
      throw InputError(path, l.number,
                       "the 3x3 part is not a rotation (max |R^T R - I| = " + std::to_string(orth) +
                           ", det = " + std::to_string(R.determinant()) + ")");
    }
    traj.T_w_b.push_back(T);
    return true;
  });
  if (traj.empty()) throw InputError(path, 0, "no poses in the trajectory file");
  return traj;
}

TrajectoryFormat DetectTrajectoryFormat(const std::string& path) {
  size_t columns = 0;
  int number = 0;
  ForEachDataLine(path, [&](const DataLine& l) {
    columns = l.tokens.size();
    number = l.number;
    return false;
  });
  if (number == 0) throw InputError(path, 0, "no poses in the trajectory file");
  if (columns == kTumColumns) return TrajectoryFormat::kTum;
  if (columns == kKittiColumns) return TrajectoryFormat::kKitti;
  throw InputError(
      path, number,
      "cannot tell the format: " + std::to_string(columns) + " values (TUM has 8, KITTI 12)");
}

Trajectory ReadTrajectory(const std::string& path, TrajectoryFormat format) {
  return format == TrajectoryFormat::kTum ? ReadTumTrajectory(path) : ReadKittiTrajectory(path);
}

void WriteTumTrajectory(const std::string& path, const Trajectory& trajectory) {
  if (!trajectory.stamped() && !trajectory.empty()) {
    throw InputError(
        path, 0,
        "a TUM file needs stamps; the trajectory from '" + trajectory.source + "' has none");
  }
  auto fp = OpenForWrite(path);
  std::fputs("# timestamp tx ty tz qx qy qz qw\n", fp.get());
  for (size_t i = 0; i < trajectory.size(); ++i) {
    const Eigen::Matrix4d& T = trajectory.T_w_b[i];
    const Eigen::Quaterniond q(Eigen::Matrix3d(T.topLeftCorner<3, 3>()));
    const Eigen::Quaterniond qn = q.normalized();
    const int64_t t = trajectory.t_ns[i];
    const int64_t sec = t / 1000000000;
    int64_t frac = t % 1000000000;
    std::string line;
    char buf[48];
    if (frac < 0) {
      std::snprintf(buf, sizeof buf, "-%lld.%09lld", static_cast<long long>(-sec),
                    static_cast<long long>(-frac));
    } else {
      std::snprintf(buf, sizeof buf, "%lld.%09lld", static_cast<long long>(sec),
                    static_cast<long long>(frac));
    }
    line += buf;
    for (int k = 0; k < 3; ++k) AppendG17(line, T(k, 3));
    AppendG17(line, qn.x());
    AppendG17(line, qn.y());
    AppendG17(line, qn.z());
    AppendG17(line, qn.w());
    line += '\n';
    std::fputs(line.c_str(), fp.get());
  }
  Finish(std::move(fp), path);
}

void WriteKittiTrajectory(const std::string& path, const Trajectory& trajectory) {
  auto fp = OpenForWrite(path);
  for (const Eigen::Matrix4d& T : trajectory.T_w_b) {
    std::string line;
    for (int r = 0; r < 3; ++r) {
      for (int c = 0; c < 4; ++c) AppendG17(line, T(r, c));
    }
    line.erase(0, 1);  // leading blank
    line += '\n';
    std::fputs(line.c_str(), fp.get());
  }
  Finish(std::move(fp), path);
}

void WriteTrajectory(const std::string& path, const Trajectory& trajectory,
                     TrajectoryFormat format) {
  if (format == TrajectoryFormat::kTum) {
    WriteTumTrajectory(path, trajectory);
  } else {
    WriteKittiTrajectory(path, trajectory);
  }
}

Trajectory TrajectoryFromStampedPoses(const std::vector<StampedPose>& poses,
                                      const std::string& source) {
  Trajectory traj;
  traj.source = source;
  traj.t_ns.reserve(poses.size());
  traj.T_w_b.reserve(poses.size());
  for (const StampedPose& p : poses) {
    Eigen::Matrix4d T = Eigen::Matrix4d::Identity();
    T.topLeftCorner<3, 3>() = p.q.normalized().toRotationMatrix();
    T.topRightCorner<3, 1>() = p.p;
    traj.t_ns.push_back(p.t_ns);
    traj.T_w_b.push_back(T);
  }
  return traj;
}

std::vector<StampedPose> StampedPosesFromTrajectory(const Trajectory& trajectory) {
  std::vector<StampedPose> out(trajectory.size());
  for (size_t i = 0; i < trajectory.size(); ++i) {
    out[i].t_ns = trajectory.stamped() ? trajectory.t_ns[i] : 0;
    out[i].q =
        Eigen::Quaterniond(Eigen::Matrix3d(trajectory.T_w_b[i].topLeftCorner<3, 3>())).normalized();
    out[i].p = trajectory.Position(i);
  }
  return out;
}

}  // namespace fusemap
