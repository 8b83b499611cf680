// Test folders under the system temp directory are removed when the test process exits, so that
// repeated runs do not fill the disk (a simulated drive is ~160 MB). Set FUSEMAP_KEEP_TEST_DIRS=1
// to keep them for inspection.
#pragma once

#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <mutex>
#include <string>
#include <system_error>
#include <vector>

namespace fusemap::test {

class TempDirRegistry {
 public:
  static TempDirRegistry& Get() {
    static TempDirRegistry registry;
    return registry;
  }
  void Add(const std::filesystem::path& p) {
    const std::lock_guard<std::mutex> lock(mutex_);
    dirs_.push_back(p);
  }
  ~TempDirRegistry() {
    const char* keep = std::getenv("FUSEMAP_KEEP_TEST_DIRS");
    if (keep != nullptr && *keep != '\0' && std::string(keep) != "0") return;
    std::error_code ec;  // a folder already gone is fine
    for (const std::filesystem::path& p : dirs_) std::filesystem::remove_all(p, ec);
  }

 private:
  TempDirRegistry() = default;
  std::mutex mutex_;
  std::vector<std::filesystem::path> dirs_;
};

/// `p`, to be removed (with its contents) when the process exits.
inline std::filesystem::path RemovedAtExit(const std::filesystem::path& p) {
  TempDirRegistry::Get().Add(p);
  return p;
}

/// An empty folder `<tmp>/<prefix>_<pid>_<name>` (removed first when it exists, and again when
/// the process exits).
inline std::filesystem::path TempDir(const std::string& prefix, const std::string& name) {
  const std::filesystem::path p = std::filesystem::temp_directory_path() /
                                  (prefix + "_" + std::to_string(::getpid()) + "_" + name);
  std::filesystem::remove_all(p);
  std::filesystem::create_directories(p);
  return RemovedAtExit(p);
}

}  // namespace fusemap::test
