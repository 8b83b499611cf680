// One YAML document read strictly for a configuration file: a second document or a key given
// twice in one map is refused (yaml-cpp alone keeps the first document and both keys, so a
// duplicated section would be silently half-read). Header-only: for the layers that link
// yaml-cpp.
#pragma once

#include <yaml-cpp/yaml.h>

#include <map>
#include <string>
#include <vector>

#include "fusemap/core/error.h"

namespace fusemap {
namespace yaml_detail {

inline void RefuseDuplicateKeys(const YAML::Node& node, const std::string& path) {
  if (node.IsMap()) {
    std::map<std::string, int> seen;  // key -> line of its first appearance
    for (const auto& kv : node) {
      const std::string key = kv.first.IsScalar() ? kv.first.Scalar() : YAML::Dump(kv.first);
      const std::string field = path.empty() ? key : path + "." + key;
      const int line = kv.first.Mark().line + 1;
      const auto [it, fresh] = seen.emplace(key, line);
      if (!fresh) {
        throw ConfigError(field, "given twice (lines " + std::to_string(it->second) + " and " +
                                     std::to_string(line) + ")");
      }
      RefuseDuplicateKeys(kv.second, field);
    }
  } else if (node.IsSequence()) {
    for (size_t i = 0; i < node.size(); ++i) {
      RefuseDuplicateKeys(node[i], path + "[" + std::to_string(i) + "]");
    }
  }
}

}  // namespace yaml_detail

/// Parses `text` as exactly one YAML document without repeated keys. Throws ConfigError with
/// field "<yaml>" when the text is no YAML or holds more than one document, and with the dotted
/// field of the repeated key otherwise. An empty text gives a null node.
inline YAML::Node LoadOneYamlDocument(const std::string& text) {
  std::vector<YAML::Node> docs;
  try {
    docs = YAML::LoadAll(text);
  } catch (const YAML::Exception& e) {
    throw ConfigError("<yaml>", std::string("not valid YAML: ") + e.what());
  }
  if (docs.size() > 1) {
    throw ConfigError("<yaml>", "holds " + std::to_string(docs.size()) +
                                    " documents (a second one starts at '---'); a "
                                    "configuration is one document");
  }
  if (docs.empty()) return YAML::Node();
  yaml_detail::RefuseDuplicateKeys(docs.front(), "");
  return docs.front();
}

}  // namespace fusemap
