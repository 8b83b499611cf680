#include "kitti_text.h"

#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <charconv>
#include <cmath>

#include "fusemap/core/error.h"

namespace fusemap::kitti_detail {

std::vector<std::string> ReadLines(const std::string& path) {
  // POSIX reads: a KITTI drive has one small text file per OXTS packet (hundreds of thousands on
  // a long drive), and an ifstream per file costs more than reading it.
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) throw InputError(path, 0, "cannot open file");
  std::string text;
  char buffer[16384];
  while (true) {
    const ssize_t got = ::read(fd, buffer, sizeof(buffer));
    if (got < 0 && errno == EINTR) continue;
    if (got < 0) {
      ::close(fd);
      throw InputError(path, static_cast<int>(std::count(text.begin(), text.end(), '\n')) + 1,
                       "read failed");
    }
    if (got == 0) break;
    text.append(buffer, static_cast<size_t>(got));
  }
  ::close(fd);
  std::vector<std::string> lines;
  size_t begin = 0;
  while (begin < text.size()) {
    size_t end = text.find('\n', begin);
    if (end == std::string::npos) end = text.size();
    size_t stop = end;
    if (stop > begin && text[stop - 1] == '\r') --stop;
    lines.emplace_back(text, begin, stop - begin);
    begin = end + 1;
  }
  return lines;
}

namespace {
bool IsSpace(char c) {
  return c == ' ' || c == '\t' || c == '\r' || c == '\n' || c == '\f' || c == '\v';
}
}  // namespace

std::vector<std::string_view> SplitWs(std::string_view line) {
  std::vector<std::string_view> out;
  size_t i = 0;
  while (i < line.size()) {
    while (i < line.size() && IsSpace(line[i])) ++i;
    const size_t b = i;
    while (i < line.size() && !IsSpace(line[i])) ++i;
    if (i > b) out.push_back(line.substr(b, i - b));
  }
  return out;
}

bool IsBlank(std::string_view line) {
  for (char c : line) {
    if (!IsSpace(c)) return false;
  }
  return true;
}

double ParseDouble(std::string_view tok, const std::string& file, int line,
                   const std::string& what) {
  std::string_view t = tok;
  if (!t.empty() && t.front() == '+') t.remove_prefix(1);  // from_chars rejects a leading '+'
  double v = 0.0;
  const auto [ptr, ec] = std::from_chars(t.data(), t.data() + t.size(), v);
  if (t.empty() || ec != std::errc() || ptr != t.data() + t.size()) {
    throw InputError(file, line, what + ": cannot parse number '" + std::string(tok) + "'");
  }
  if (!std::isfinite(v)) {
    throw InputError(file, line, what + ": non-finite value '" + std::string(tok) + "'");
  }
  return v;
}

std::vector<double> ParseDoubles(std::string_view text, size_t n, const std::string& file, int line,
                                 const std::string& what) {
  const std::vector<std::string_view> tok = SplitWs(text);
  if (tok.size() != n) {
    throw InputError(
        file, line,
        what + ": expected " + std::to_string(n) + " numbers, found " + std::to_string(tok.size()));
  }
  std::vector<double> v(n);
  for (size_t i = 0; i < n; ++i) v[i] = ParseDouble(tok[i], file, line, what);
  return v;
}

}  // namespace fusemap::kitti_detail
