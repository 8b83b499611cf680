#include "fusemap/io/euroc_csv.h"

#include <charconv>
#include <cmath>
#include <fstream>
#include <sstream>
#include <string_view>

#include "fusemap/core/conventions.h"
#include "fusemap/core/error.h"
#include "fusemap/core/so3.h"

namespace fusemap {
namespace {

std::string_view Trim(std::string_view s) {
  const auto b = s.find_first_not_of(" \t\r");
  if (b == std::string_view::npos) return {};
  const auto e = s.find_last_not_of(" \t\r");
  return s.substr(b, e - b + 1);
}

// Far beyond what an IMU measures (tactical gyros saturate near 35 rad/s, high-g accelerometers
// near 4000 m/s^2): values past these are corrupt, and their squares overflow the covariances.
constexpr double kMaxGyroRadPerS = 1e3;
constexpr double kMaxAccMPerS2 = 1e5;

// Splits a comma-separated line into exactly `expected` numbers: the first as int64 (stamp), the
// rest as finite doubles.
void ParseLine(const std::string& path, int line_no, const std::string& line, size_t expected,
               int64_t* stamp, std::vector<double>* values) {
  std::vector<std::string_view> fields;
  std::string_view rest(line);
  while (true) {
    const auto comma = rest.find(',');
    fields.push_back(Trim(rest.substr(0, comma)));
    if (comma == std::string_view::npos) break;
    rest.remove_prefix(comma + 1);
  }
  if (fields.size() != expected) {
    throw InputError(path, line_no,
                     "expected " + std::to_string(expected) + " comma-separated fields, found " +
                         std::to_string(fields.size()));
  }
  const std::string_view t = fields[0];
  const auto [tp, tec] = std::from_chars(t.data(), t.data() + t.size(), *stamp);
  if (tec != std::errc() || tp != t.data() + t.size()) {
    throw InputError(path, line_no, "timestamp '" + std::string(t) + "' is not an integer [ns]");
  }
  values->resize(expected - 1);
  for (size_t k = 1; k < expected; ++k) {
    const std::string_view f = fields[k];
    double v = 0.0;
    const auto [p, ec] = std::from_chars(f.data(), f.data() + f.size(), v);
    if (ec != std::errc() || p != f.data() + f.size()) {
      throw InputError(
          path, line_no,
          "field " + std::to_string(k + 1) + " '" + std::string(f) + "' is not a number");
    }
    if (!std::isfinite(v)) {
      throw InputError(path, line_no, "field " + std::to_string(k + 1) + " is not finite");
    }
    (*values)[k - 1] = v;
  }
}

void CheckOrder(const std::string& path, int line_no, int64_t prev, int64_t t, bool have_prev) {
  if (!have_prev) return;
  if (t == prev) throw InputError(path, line_no, "repeated timestamp " + std::to_string(t) + " ns");
  if (t < prev) {
    throw InputError(path, line_no,
                     "timestamp " + std::to_string(t) + " ns goes backwards (previous " +
                         std::to_string(prev) + " ns)");
  }
}

// Calls on_row(line_no, stamp, values) for every data line.
template <typename OnRow>
void ForEachRow(const std::string& path, size_t fields, OnRow&& on_row) {
  std::ifstream in(path);
  if (!in) throw InputError(path, 0, "cannot open file");
  std::string line;
  int line_no = 0;
  int64_t stamp = 0;
  std::vector<double> values;
  while (std::getline(in, line)) {
    ++line_no;
    const std::string_view t = Trim(line);
    if (t.empty() || t.front() == '#') continue;
    ParseLine(path, line_no, line, fields, &stamp, &values);
    on_row(line_no, stamp, values);
  }
  if (in.bad()) throw InputError(path, line_no, "read error");
}

}  // namespace

std::vector<ImuSample> ReadEurocImu(const std::string& path, const EurocReadOptions& options) {
  std::vector<ImuSample> out;
  ForEachRow(path, 7, [&](int line_no, int64_t t, const std::vector<double>& v) {
    if (!out.empty()) {
      CheckOrder(path, line_no, out.back().t_ns, t, true);
      // In double: the int64 difference of two far-apart stamps overflows.
      const double gap = 1e-9 * (static_cast<double>(t) - static_cast<double>(out.back().t_ns));
      if (options.max_imu_gap_s > 0.0 && gap > options.max_imu_gap_s) {
        std::ostringstream os;
        os << "gap of " << gap << " s since the previous IMU sample exceeds the limit of "
           << options.max_imu_gap_s << " s";
        throw InputError(path, line_no, os.str());
      }
    }
    ImuSample s;
    s.t_ns = t;
    s.gyro = Eigen::Vector3d(v[0], v[1], v[2]);
    s.acc = Eigen::Vector3d(v[3], v[4], v[5]);
    if (s.gyro.cwiseAbs().maxCoeff() > kMaxGyroRadPerS ||
        s.acc.cwiseAbs().maxCoeff() > kMaxAccMPerS2) {
      std::ostringstream os;
      os << "IMU sample beyond any sensor's range (|gyro| <= " << kMaxGyroRadPerS
         << " rad/s, |acc| <= " << kMaxAccMPerS2 << " m/s^2 per axis)";
      throw InputError(path, line_no, os.str());
    }
    out.push_back(s);
  });
  if (out.empty()) throw InputError(path, 0, "no IMU samples");
  return out;
}

std::vector<NavState> ReadEurocGroundTruth(const std::string& path) {
  std::vector<NavState> out;
  ForEachRow(path, 17, [&](int line_no, int64_t t, const std::vector<double>& v) {
    if (!out.empty()) CheckOrder(path, line_no, out.back().t_ns, t, true);
    const double qn = std::sqrt(v[3] * v[3] + v[4] * v[4] + v[5] * v[5] + v[6] * v[6]);
    if (std::abs(qn - 1.0) > 1e-3) {
      std::ostringstream os;
      os << "quaternion norm " << qn << " is not 1";
      throw InputError(path, line_no, os.str());
    }
    NavState s;
    s.t_ns = t;
    s.p = Eigen::Vector3d(v[0], v[1], v[2]);
    s.q = so3::QuatFromWxyz(v[3], v[4], v[5], v[6]);
    s.v = Eigen::Vector3d(v[7], v[8], v[9]);
    s.bg = Eigen::Vector3d(v[10], v[11], v[12]);
    s.ba = Eigen::Vector3d(v[13], v[14], v[15]);
    out.push_back(s);
  });
  if (out.empty()) throw InputError(path, 0, "no ground-truth states");
  return out;
}

}  // namespace fusemap
