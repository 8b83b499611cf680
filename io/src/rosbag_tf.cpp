#include "rosbag_tf.h"

#include <map>
#include <queue>
#include <set>

namespace ros::message_traits {
const char* Definition<fusemap::rosbag_detail::TfMessage>::value() {
  // The message's own definition text followed by its dependencies, as genmsg writes it.
  return "geometry_msgs/TransformStamped[] transforms\n"
         "\n"
         "================================================================================\n"
         "MSG: geometry_msgs/TransformStamped\n"
         "Header header\n"
         "string child_frame_id\n"
         "Transform transform\n"
         "\n"
         "================================================================================\n"
         "MSG: std_msgs/Header\n"
         "uint32 seq\n"
         "time stamp\n"
         "string frame_id\n"
         "\n"
         "================================================================================\n"
         "MSG: geometry_msgs/Transform\n"
         "Vector3 translation\n"
         "Quaternion rotation\n"
         "\n"
         "================================================================================\n"
         "MSG: geometry_msgs/Vector3\n"
         "float64 x\n"
         "float64 y\n"
         "float64 z\n"
         "\n"
         "================================================================================\n"
         "MSG: geometry_msgs/Quaternion\n"
         "float64 x\n"
         "float64 y\n"
         "float64 z\n"
         "float64 w\n";
}
}  // namespace ros::message_traits

namespace fusemap::rosbag_detail {

std::string FrameName(const std::string& frame_id) {
  size_t a = 0;
  while (a < frame_id.size() && frame_id[a] == '/') ++a;
  return frame_id.substr(a);
}

std::vector<StaticTransform> ToStaticTransforms(const TfMessage& msg) {
  std::vector<StaticTransform> out;
  for (const geometry_msgs::TransformStamped& t : msg.transforms) {
    const auto& r = t.transform.rotation;
    const auto& p = t.transform.translation;
    Eigen::Quaterniond q(r.w, r.x, r.y, r.z);
    const Eigen::Vector3d v(p.x, p.y, p.z);
    if (!q.coeffs().allFinite() || !v.allFinite() || q.norm() < 1e-6) continue;
    out.push_back(
        {FrameName(t.header.frame_id), FrameName(t.child_frame_id), SE3(q.normalized(), v)});
  }
  return out;
}

bool ResolveTransform(const std::vector<StaticTransform>& edges, const std::string& target,
                      const std::string& source, SE3* T_target_source) {
  if (target.empty() || source.empty()) return false;
  // Breadth-first from the target: pose of every reached frame in the target frame.
  std::map<std::string, SE3> reached = {{target, SE3()}};
  std::queue<std::string> open;
  open.push(target);
  while (!open.empty()) {
    const std::string f = open.front();
    open.pop();
    const SE3 T_t_f = reached.at(f);
    for (const StaticTransform& e : edges) {
      std::string next;
      SE3 T_f_next;
      if (e.parent == f) {
        next = e.child;
        T_f_next = e.T_parent_child;
      } else if (e.child == f) {
        next = e.parent;
        T_f_next = e.T_parent_child.Inverse();
      } else {
        continue;
      }
      if (reached.count(next)) continue;
      reached[next] = T_t_f * T_f_next;
      open.push(next);
    }
  }
  const auto it = reached.find(source);
  if (it == reached.end()) return false;
  *T_target_source = it->second;
  return true;
}

}  // namespace fusemap::rosbag_detail

namespace fusemap::rosbag_detail {

void ApplyStaticTransforms(const std::vector<StaticTransform>& edges, bool has_tf,
                           const SensorFrames& frames, Extrinsics* extrinsics,
                           std::vector<std::string>* notes) {
  const std::string body = FrameName(frames.imu);
  auto resolve = [&](const std::string& frame, const char* what, SE3* T) {
    if (frame.empty()) return false;
    const std::string f = FrameName(frame);
    if (!body.empty() && ResolveTransform(edges, body, f, T)) {
      notes->push_back(std::string(what) + " from /tf_static (" + body + " <- " + f + ")");
      return true;
    }
    const std::string why = body.empty() ? "no IMU frame to refer it to"
                            : has_tf     ? "/tf_static does not join " + body + " and " + f
                                         : "the bag has no /tf_static";
    notes->push_back(std::string(what) + " not in the bag (" + why + ")");
    return false;
  };
  SE3 T;
  if (!frames.lidar.empty()) {
    if (resolve(frames.lidar, "lidar-IMU extrinsic T_b_l", &T)) {
      extrinsics->T_b_l = T;
      extrinsics->has_T_b_l = true;
    } else {
      notes->back() += ": the configured extrinsics.* or else the identity";
    }
  }
  if (!frames.wheel.empty() && resolve(frames.wheel, "wheel-odometry frame T_b_o", &T)) {
    extrinsics->T_b_o = T;
    extrinsics->has_T_b_o = true;
  }
  if (!frames.gnss.empty() && resolve(frames.gnss, "GNSS antenna p_b_a", &T)) {
    extrinsics->p_b_a = T.p;
    extrinsics->has_p_b_a = true;
  }
}

}  // namespace fusemap::rosbag_detail
