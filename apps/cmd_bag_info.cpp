// `fusemap bag-info FILE`: what a ROS1 bag or a ROS 2 bag folder holds (from its index or its
// storage's tables; no message is decoded).
#include <fmt/core.h>

#include <algorithm>
#include <nlohmann/json.hpp>

#include "commands.h"
#include "fusemap/io/rosbag2_reader.h"
#include "fusemap/io/rosbag_reader.h"

namespace fusemap::app {

int RunBagInfo(const BagInfoOptions& options) {
  const BagInfo info = LooksLikeRosbag2(options.file) ? ReadRosbag2Info(options.file)
                                                      : ReadBagInfo(options.file);
  const double duration = 1e-9 * static_cast<double>(info.t_end_ns - info.t_begin_ns);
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
    fmt::print("{}\n", j.dump(2));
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
