#include "fusemap/io/topic_select.h"

#include <algorithm>

#include "fusemap/core/error.h"

namespace fusemap {
namespace {

std::string ListTopics(const std::vector<BagTopicInfo>& topics) {
  if (topics.empty()) return "the bag has no topics";
  std::string out = "the bag has:";
  for (const BagTopicInfo& t : topics) out += " " + t.topic + " (" + t.type + ")";
  return out;
}

std::string JoinTypes(const std::vector<std::string>& types) {
  std::string out;
  for (const std::string& t : types) out += (out.empty() ? "" : " or ") + t;
  return out;
}

bool Accepted(const BagSensorKind& kind, const std::string& type) {
  const std::string t = Ros1TypeName(type);
  return std::find(kind.types.begin(), kind.types.end(), t) != kind.types.end();
}

std::string* Field(RosbagTopics& t, size_t i) {
  std::string* fields[] = {&t.imu, &t.wheel, &t.gnss, &t.lidar};
  return fields[i];
}

// The configured topic checked against the bag.
void CheckConfigured(const std::vector<BagTopicInfo>& topics, const BagSensorKind& kind,
                     const std::string& name, const std::string& bag_path) {
  const auto it = std::find_if(topics.begin(), topics.end(),
                               [&](const BagTopicInfo& t) { return t.topic == name; });
  if (it == topics.end()) {
    throw InputError(bag_path, 0,
                     std::string("configured topic ") + name + " (" + kind.config_key +
                         ") is not in the bag; " + ListTopics(topics));
  }
  if (!Accepted(kind, it->type)) {
    throw InputError(bag_path, 0,
                     "topic " + name + " has type " + it->type +
                         ", which is not supported here (expected " + JoinTypes(kind.types) + ")");
  }
}

}  // namespace

const std::vector<BagSensorKind>& BagSensorKinds() {
  static const std::vector<BagSensorKind> kinds = {
      {"imu", "input.topic_imu", {"sensor_msgs/Imu"}},
      {"wheel", "input.topic_wheel", {"nav_msgs/Odometry", "geometry_msgs/TwistStamped"}},
      {"gnss", "input.topic_gnss", {"sensor_msgs/NavSatFix"}},
      {"lidar", "input.topic_lidar", {"sensor_msgs/PointCloud2"}}};
  return kinds;
}

std::string Ros1TypeName(const std::string& type) {
  const size_t a = type.find("/msg/");
  if (a == std::string::npos) return type;
  return type.substr(0, a) + type.substr(a + 4);
}

RosbagTopics SelectBagTopics(const std::vector<BagTopicInfo>& topics,
                             const RosbagTopics& configured, const std::string& bag_path,
                             std::vector<std::string>* notes) {
  RosbagTopics out = configured;
  std::vector<std::string> said;
  const std::vector<BagSensorKind>& kinds = BagSensorKinds();
  for (size_t i = 0; i < kinds.size(); ++i) {
    const BagSensorKind& kind = kinds[i];
    std::string* chosen = Field(out, i);
    if (!chosen->empty()) {
      CheckConfigured(topics, kind, *chosen, bag_path);
      continue;
    }
    std::vector<const BagTopicInfo*> candidates;
    for (const BagTopicInfo& t : topics) {
      if (t.count > 0 && Accepted(kind, t.type)) candidates.push_back(&t);
    }
    if (candidates.size() > 1) {
      std::string names;
      for (const BagTopicInfo* t : candidates) {
        names += (names.empty() ? "" : ", ") + t->topic + " (" + t->type + ")";
      }
      throw InputError(bag_path, 0,
                       std::string("more than one ") + kind.name + " topic: " + names + "; set " +
                           kind.config_key + " to the one to read");
    }
    if (candidates.empty()) {
      said.push_back(std::string("no ") + kind.name + " topic (" + JoinTypes(kind.types) +
                     ") in the bag: " + kind.name + " not read");
      continue;
    }
    *chosen = candidates.front()->topic;
    said.push_back(std::string(kind.name) + ": " + *chosen + " (" + candidates.front()->type +
                   "), the bag's only topic of that type");
  }
  if (out.imu.empty() && out.wheel.empty() && out.gnss.empty() && out.lidar.empty()) {
    throw InputError(
        bag_path, 0,
        "no topic fusemap reads (sensor_msgs/Imu, nav_msgs/Odometry, "
        "geometry_msgs/TwistStamped, sensor_msgs/NavSatFix, sensor_msgs/PointCloud2); " +
            ListTopics(topics));
  }
  if (notes) notes->insert(notes->end(), said.begin(), said.end());
  return out;
}

}  // namespace fusemap
