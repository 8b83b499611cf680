#include "fusemap/io/kitti_time.h"

#include <cmath>
#include <cstdio>
#include <limits>

#include "fusemap/core/error.h"
#include "kitti_text.h"

namespace fusemap {
namespace {

// Days since 1970-01-01 of a proleptic Gregorian date (H. Hinnant's days_from_civil algorithm).
int64_t DaysFromCivil(int64_t y, int64_t m, int64_t d) {
  y -= m <= 2 ? 1 : 0;
  const int64_t era = (y >= 0 ? y : y - 399) / 400;
  const int64_t yoe = y - era * 400;
  const int64_t doy = (153 * (m + (m > 2 ? -3 : 9)) + 2) / 5 + d - 1;
  const int64_t doe = yoe * 365 + yoe / 4 - yoe / 100 + doy;
  return era * 146097 + doe - 719468;
}

// The inverse: civil date of a day count.
void CivilFromDays(int64_t z, int64_t* y, int* m, int* d) {
  z += 719468;
  const int64_t era = (z >= 0 ? z : z - 146096) / 146097;
  const int64_t doe = z - era * 146097;
  const int64_t yoe = (doe - doe / 1460 + doe / 36524 - doe / 146096) / 365;
  const int64_t doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
  const int64_t mp = (5 * doy + 2) / 153;
  *d = static_cast<int>(doy - (153 * mp + 2) / 5 + 1);
  *m = static_cast<int>(mp < 10 ? mp + 3 : mp - 9);
  *y = yoe + era * 400 + (*m <= 2 ? 1 : 0);
}

bool IsLeap(int64_t y) { return (y % 4 == 0 && y % 100 != 0) || y % 400 == 0; }

int DaysInMonth(int64_t y, int m) {
  static constexpr int kDays[12] = {31, 28, 31, 30, 31, 30, 31, 31, 30, 31, 30, 31};
  return m == 2 && IsLeap(y) ? 29 : kDays[m - 1];
}

// Reads exactly n digits at s[*i]; false when any is not a digit.
bool Digits(std::string_view s, size_t* i, size_t n, int64_t* out) {
  if (*i + n > s.size()) return false;
  int64_t v = 0;
  for (size_t k = 0; k < n; ++k) {
    const char c = s[*i + k];
    if (c < '0' || c > '9') return false;
    v = v * 10 + (c - '0');
  }
  *i += n;
  *out = v;
  return true;
}

bool Expect(std::string_view s, size_t* i, char c) {
  if (*i >= s.size() || s[*i] != c) return false;
  ++*i;
  return true;
}

}  // namespace

int64_t ParseKittiTimestamp(std::string_view text, const std::string& file, int line) {
  std::string_view s = text;
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t' || s.back() == '\r'))
    s.remove_suffix(1);
  const auto bad = [&](const std::string& why) {
    return InputError(file, line, "bad time stamp '" + std::string(text) + "': " + why);
  };
  size_t i = 0;
  int64_t y = 0, mo = 0, d = 0, h = 0, mi = 0, sec = 0;
  if (!(Digits(s, &i, 4, &y) && Expect(s, &i, '-') && Digits(s, &i, 2, &mo) && Expect(s, &i, '-') &&
        Digits(s, &i, 2, &d))) {
    throw bad("expected YYYY-MM-DD hh:mm:ss[.fraction]");
  }
  if (i >= s.size() || (s[i] != ' ' && s[i] != 'T'))
    throw bad("expected YYYY-MM-DD hh:mm:ss[.fraction]");
  ++i;
  if (!(Digits(s, &i, 2, &h) && Expect(s, &i, ':') && Digits(s, &i, 2, &mi) && Expect(s, &i, ':') &&
        Digits(s, &i, 2, &sec))) {
    throw bad("expected YYYY-MM-DD hh:mm:ss[.fraction]");
  }
  int64_t frac_ns = 0;
  if (i < s.size()) {
    if (s[i] != '.') throw bad("unexpected text after the seconds");
    ++i;
    size_t nd = 0;
    for (; i < s.size(); ++i, ++nd) {
      const char c = s[i];
      if (c < '0' || c > '9') throw bad("fraction must be digits");
      if (nd >= 9) throw bad("more than 9 fraction digits");
      frac_ns = frac_ns * 10 + (c - '0');
    }
    for (; nd < 9; ++nd) frac_ns *= 10;
  }
  // int64 nanoseconds since 1970 span 1677-09-21 .. 2262-04-11.
  if (y < 1678 || y > 2261) throw bad("year out of range (1678-2261)");
  if (mo < 1 || mo > 12) throw bad("month out of range");
  if (d < 1 || d > DaysInMonth(y, static_cast<int>(mo))) throw bad("day out of range");
  if (h > 23 || mi > 59 || sec > 60) throw bad("time of day out of range");
  const int64_t secs = DaysFromCivil(y, mo, d) * 86400 + h * 3600 + mi * 60 + sec;
  return secs * 1000000000LL + frac_ns;
}

std::string FormatKittiTimestamp(int64_t t_ns) {
  int64_t secs = t_ns / 1000000000LL;
  int64_t frac = t_ns % 1000000000LL;
  if (frac < 0) {
    frac += 1000000000LL;
    --secs;
  }
  int64_t days = secs / 86400;
  int64_t sod = secs % 86400;
  if (sod < 0) {
    sod += 86400;
    --days;
  }
  int64_t y = 0;
  int m = 0, d = 0;
  CivilFromDays(days, &y, &m, &d);
  char buf[64];
  std::snprintf(buf, sizeof(buf), "%04lld-%02d-%02d %02d:%02d:%02d.%09lld",
                static_cast<long long>(y), m, d, static_cast<int>(sod / 3600),
                static_cast<int>(sod / 60 % 60), static_cast<int>(sod % 60),
                static_cast<long long>(frac));
  return buf;
}

std::vector<int64_t> ReadKittiTimestamps(const std::string& path) {
  const std::vector<std::string> lines = kitti_detail::ReadLines(path);
  size_t n = lines.size();
  while (n > 0 && kitti_detail::IsBlank(lines[n - 1])) --n;
  std::vector<int64_t> t(n);
  for (size_t k = 0; k < n; ++k) {
    const int line = static_cast<int>(k) + 1;
    if (kitti_detail::IsBlank(lines[k]))
      throw InputError(path, line, "blank line among time stamps");
    t[k] = ParseKittiTimestamp(lines[k], path, line);
    if (k > 0 && t[k] < t[k - 1]) {
      throw InputError(path, line,
                       "time stamp '" + lines[k] + "' goes backwards (previous line is " +
                           std::to_string(t[k - 1] - t[k]) + " ns later)");
    }
  }
  return t;
}

int64_t ParseSecondsToNs(std::string_view text, const std::string& file, int line) {
  std::string_view s = text;
  const auto bad = [&]() {
    return InputError(file, line, "bad time in seconds '" + std::string(text) + "'");
  };
  if (s.empty()) throw bad();
  const bool has_exp = s.find_first_of("eE") != std::string_view::npos;
  if (has_exp) {
    const double v = kitti_detail::ParseDouble(s, file, line, "time [s]");
    if (std::abs(v) > 9.0e9) throw bad();
    return static_cast<int64_t>(std::llround(v * 1e9));
  }
  size_t i = 0;
  bool neg = false;
  if (s[0] == '-' || s[0] == '+') {
    neg = s[0] == '-';
    ++i;
  }
  int64_t whole = 0, frac = 0;
  size_t nwhole = 0, nfrac = 0;
  for (; i < s.size() && s[i] >= '0' && s[i] <= '9'; ++i, ++nwhole) {
    if (nwhole >= 10) throw bad();  // > 9.999e9 s overflows int64 ns
    whole = whole * 10 + (s[i] - '0');
  }
  if (whole > 9000000000) throw bad();  // the bound of the exponent form: ten digits overflow too
  bool round_up = false;
  if (i < s.size() && s[i] == '.') {
    for (++i; i < s.size() && s[i] >= '0' && s[i] <= '9'; ++i, ++nfrac) {
      if (nfrac < 9) {
        frac = frac * 10 + (s[i] - '0');
      } else if (nfrac == 9) {
        round_up = s[i] >= '5';
      }
    }
  }
  if (i != s.size() || nwhole + nfrac == 0) throw bad();
  for (size_t k = std::min<size_t>(nfrac, 9); k < 9; ++k) frac *= 10;
  const int64_t ns = whole * 1000000000LL + frac + (round_up ? 1 : 0);
  return neg ? -ns : ns;
}

}  // namespace fusemap
