#include "rosbag2_metadata.h"

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "fusemap/core/error.h"

namespace fusemap::rosbag2_detail {
namespace {

namespace fs = std::filesystem;

constexpr const char* kRoot = "rosbag2_bagfile_information";

bool IsDir(const fs::path& p) {
  std::error_code ec;
  return fs::is_directory(p, ec);
}
bool IsFile(const fs::path& p) {
  std::error_code ec;
  return fs::is_regular_file(p, ec);
}

// The .db3 files directly in `folder`, sorted by name.
std::vector<std::string> Db3Files(const fs::path& folder) {
  std::vector<std::string> out;
  std::error_code ec;
  for (fs::directory_iterator it(folder, ec), end; !ec && it != end; it.increment(ec)) {
    if (it->path().extension() == ".db3") out.push_back(it->path().filename().string());
  }
  std::sort(out.begin(), out.end());
  return out;
}

// Line (1-based) of a node, 0 when the node has no position (absent keys).
int LineOf(const YAML::Node& n) { return n.Mark().line >= 0 ? n.Mark().line + 1 : 0; }

class Parser {
 public:
  explicit Parser(const std::string& file) : file_(file) {}

  [[noreturn]] void Fail(const YAML::Node& at, const std::string& why) const {
    throw InputError(file_, LineOf(at), why);
  }

  YAML::Node Child(const YAML::Node& map, const char* key, const std::string& where) const {
    const YAML::Node n = map[key];
    if (!n) Fail(map, where + " has no '" + key + "'");
    return n;
  }

  template <typename T>
  T Scalar(const YAML::Node& map, const char* key, const std::string& where) const {
    const YAML::Node n = Child(map, key, where);
    try {
      if (!n.IsScalar()) throw YAML::Exception(n.Mark(), "not a scalar");
      return n.as<T>();
    } catch (const YAML::Exception&) {
      Fail(n, where + "." + key + " is not a " + TypeName<T>() + ": '" + Dump(n) + "'");
    }
  }

  YAML::Node Sequence(const YAML::Node& map, const char* key, const std::string& where) const {
    const YAML::Node n = Child(map, key, where);
    if (!n.IsSequence()) Fail(n, where + "." + key + " is not a list");
    return n;
  }

  YAML::Node Map(const YAML::Node& map, const char* key, const std::string& where) const {
    const YAML::Node n = Child(map, key, where);
    if (!n.IsMap()) Fail(n, where + "." + key + " is not a map");
    return n;
  }

 private:
  template <typename T>
  static const char* TypeName() {
    if constexpr (std::is_same_v<T, std::string>) return "string";
    return "number";
  }
  static std::string Dump(const YAML::Node& n) {
    std::ostringstream os;
    os << n;
    return os.str();
  }
  const std::string& file_;
};

void ReadTopics(const Parser& p, const YAML::Node& info, BagMetadata& m) {
  const std::string where = std::string(kRoot) + ".topics_with_message_count";
  for (const YAML::Node& entry : p.Sequence(info, "topics_with_message_count", kRoot)) {
    if (!entry.IsMap()) p.Fail(entry, where + ": an entry is not a map");
    const YAML::Node meta = p.Map(entry, "topic_metadata", where);
    TopicMetadata t;
    t.name = p.Scalar<std::string>(meta, "name", where + ".topic_metadata");
    t.type = p.Scalar<std::string>(meta, "type", where + ".topic_metadata");
    t.serialization_format =
        p.Scalar<std::string>(meta, "serialization_format", where + ".topic_metadata");
    t.message_count = p.Scalar<uint64_t>(entry, "message_count", where);
    m.topics.push_back(std::move(t));
  }
}

void ReadFiles(const Parser& p, const YAML::Node& info, BagMetadata& m) {
  for (const YAML::Node& f : p.Sequence(info, "relative_file_paths", kRoot)) {
    if (!f.IsScalar()) p.Fail(f, std::string(kRoot) + ".relative_file_paths: not a file name");
    const fs::path file = fs::path(m.folder) / f.as<std::string>();
    if (!IsFile(file)) {
      p.Fail(f, "lists the storage file " + file.string() + ", which does not exist");
    }
    m.files.push_back(file.string());
  }
  if (m.files.empty()) p.Fail(info, std::string(kRoot) + ".relative_file_paths is empty");
}

}  // namespace

std::string BagFolderOf(const std::string& path) {
  const fs::path p(path);
  if (!IsDir(p) && (p.filename() == "metadata.yaml" || p.extension() == ".db3")) {
    return p.parent_path().empty() ? std::string(".") : p.parent_path().string();
  }
  return path;
}

BagMetadata ReadBagMetadata(const std::string& path) {
  BagMetadata m;
  m.folder = BagFolderOf(path);
  m.metadata_path = (fs::path(m.folder) / "metadata.yaml").string();
  if (!IsDir(m.folder)) throw InputError(m.folder, 0, "no such ROS 2 bag folder");
  if (!IsFile(m.metadata_path)) {
    const std::vector<std::string> db3 = Db3Files(m.folder);
    std::string held = "no .db3 file either";
    if (!db3.empty()) {
      held = "only";
      for (const std::string& f : db3) held += " " + f;
    }
    throw InputError(m.metadata_path, 0,
                     "metadata.yaml is missing: a ROS 2 bag folder holds metadata.yaml beside its "
                     ".db3 files (`ros2 bag reindex` writes it again); the folder holds " +
                         held);
  }
  YAML::Node root;
  try {
    root = YAML::LoadFile(m.metadata_path);
  } catch (const YAML::Exception& e) {
    throw InputError(m.metadata_path, e.mark.line >= 0 ? e.mark.line + 1 : 0,
                     "not valid YAML: " + e.msg);
  }
  const Parser p(m.metadata_path);
  if (!root.IsMap() || !root[kRoot] || !root[kRoot].IsMap()) {
    p.Fail(root, std::string("not a ROS 2 bag's metadata: no '") + kRoot + "' map");
  }
  const YAML::Node info = root[kRoot];
  m.version = p.Scalar<int>(info, "version", kRoot);
  m.storage_identifier = p.Scalar<std::string>(info, "storage_identifier", kRoot);
  if (m.storage_identifier != "sqlite3") {
    p.Fail(info["storage_identifier"],
           "storage '" + m.storage_identifier + "' is not supported (fusemap reads sqlite3 bags)");
  }
  const YAML::Node compression = info["compression_format"];
  if (compression && compression.IsScalar() && !compression.as<std::string>().empty()) {
    p.Fail(compression, "compressed bags (" + compression.as<std::string>() +
                            ") are not supported; `ros2 bag convert` writes an uncompressed copy");
  }
  ReadFiles(p, info, m);
  ReadTopics(p, info, m);
  const std::string dur = std::string(kRoot) + ".duration";
  const std::string start = std::string(kRoot) + ".starting_time";
  m.duration_ns = p.Scalar<int64_t>(p.Map(info, "duration", kRoot), "nanoseconds", dur);
  m.starting_time_ns =
      p.Scalar<int64_t>(p.Map(info, "starting_time", kRoot), "nanoseconds_since_epoch", start);
  m.message_count = p.Scalar<uint64_t>(info, "message_count", kRoot);
  return m;
}

}  // namespace fusemap::rosbag2_detail
