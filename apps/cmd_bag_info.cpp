// `fusemap bag-info FILE`: what a ROS1 bag or a ROS 2 bag folder holds (from its index or its
// storage's tables; no message is decoded).
#include <fmt/core.h>

#include <algorithm>
#include <nlohmann/json.hpp>

#include "commands.h"
#include "fusemap/core/error.h"
#include "fusemap/io/rosbag2_reader.h"
#include "fusemap/io/rosbag_reader.h"

namespace fusemap::app {
namespace {

// Whether `s` is well-formed UTF-8 (JSON text must be; a bag's strings need not be).
bool IsUtf8(const std::string& s) {
  size_t i = 0;
  while (i < s.size()) {
    const auto c = static_cast<unsigned char>(s[i]);
    size_t extra = 0;
    unsigned min = 0;
    unsigned cp = 0;
    if (c < 0x80) {
      ++i;
      continue;
    }
    if ((c & 0xE0) == 0xC0) {
      extra = 1;
      min = 0x80;
      cp = c & 0x1F;
    } else if ((c & 0xF0) == 0xE0) {
      extra = 2;
      min = 0x800;
      cp = c & 0x0F;
    } else if ((c & 0xF8) == 0xF0) {
      extra = 3;
      min = 0x10000;
      cp = c & 0x07;
    } else {
      return false;
    }
    for (size_t k = 1; k <= extra; ++k) {
      if (i + k >= s.size()) return false;
      const auto d = static_cast<unsigned char>(s[i + k]);
      if ((d & 0xC0) != 0x80) return false;
      cp = (cp << 6) | (d & 0x3F);
    }
    if (cp < min || cp > 0x10FFFF || (cp >= 0xD800 && cp <= 0xDFFF)) return false;
    i += extra + 1;
  }
  return true;
}

// The string with every byte outside printable ASCII as \xNN, for a message.
std::string Escaped(const std::string& s) {
  std::string out;
  for (const char ch : s) {
    const auto c = static_cast<unsigned char>(ch);
    out += (c >= 0x20 && c < 0x7F) ? std::string(1, ch) : fmt::format("\\x{:02X}", c);
  }
  return out;
}

}  // namespace

int RunBagInfo(const BagInfoOptions& options) {
  const BagInfo info =
      LooksLikeRosbag2(options.file) ? ReadRosbag2Info(options.file) : ReadBagInfo(options.file);
  if (options.json) {
    for (const BagTopicInfo& t : info.topics) {
      for (const std::string* s : {&t.topic, &t.type}) {
        if (!IsUtf8(*s)) {
          throw InputError(options.file, 0,
                           "topic '" + Escaped(t.topic) + "' (type '" + Escaped(t.type) +
                               "') is not valid UTF-8, so it cannot be written as JSON");
        }
      }
    }
  }
  // In double: the int64 difference of stamps far apart would overflow.
  const double duration =
      1e-9 * (static_cast<double>(info.t_end_ns) - static_cast<double>(info.t_begin_ns));
  if (options.json) {
    nlohmann::json j;
    j["path"] = info.path;
    j["size_bytes"] = info.size_bytes;
    j["messages"] = info.messages;
    j["t_begin_ns"] = info.t_begin_ns;
    j["t_end_ns"] = info.t_end_ns;
    j["duration_s"] = duration;
    j["topics"] = nlohmann::json::array();
    for (const BagTopicInfo& t : info.topics) {
      j["topics"].push_back({{"topic", t.topic},
                             {"type", t.type},
                             {"count", t.count},
                             {"rate_hz", t.rate_hz},
                             {"t_first_ns", t.t_first_ns},
                             {"t_last_ns", t.t_last_ns}});
    }
    // The path is the user's own spelling; a byte that is not UTF-8 in it is shown as U+FFFD.
    fmt::print("{}\n", j.dump(2, ' ', false, nlohmann::json::error_handler_t::replace));
    return 0;
  }
  fmt::print("{}\n", info.path);
  fmt::print("  {:.1f} MB, {} messages, {:.1f} s ({:.3f} .. {:.3f})\n", info.size_bytes / 1e6,
             info.messages, duration, 1e-9 * static_cast<double>(info.t_begin_ns),
             1e-9 * static_cast<double>(info.t_end_ns));
  size_t width = 5;
  for (const BagTopicInfo& t : info.topics) width = std::max(width, t.topic.size());
  size_t type_width = 28;
  for (const BagTopicInfo& t : info.topics) type_width = std::max(type_width, t.type.size());
  fmt::print("  {:<{}}  {:<{}} {:>8} {:>9}\n", "topic", width, "type", type_width, "count", "rate");
  for (const BagTopicInfo& t : info.topics) {
    fmt::print("  {:<{}}  {:<{}} {:>8} {:>6.2f} Hz\n", t.topic, width, t.type, type_width, t.count,
               t.rate_hz);
  }
  return 0;
}

}  // namespace fusemap::app
