// What every fuzz target checks: a reader given arbitrary bytes either throws a typed fusemap
// error (fusemap::Error or a subclass) or returns a result that holds only finite numbers. A
// crash, a hang (libFuzzer's -timeout), any other exception type, or a non-finite value in an
// accepted result is a failure; the target then reports it on stderr and traps.
//
// A new reader needs one source with LLVMFuzzerTestOneInput and one fusemap_fuzz_target() line
// in fuzz/CMakeLists.txt. Readers that take a path get the bytes through TempInput().
#pragma once

#include <unistd.h>

#include <Eigen/Core>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <filesystem>
#include <fstream>
#include <string>
#include <string_view>
#include <system_error>
#include <vector>

#include "fusemap/core/error.h"

namespace fusemap::fuzz {

/// Reports a broken rule and stops the run (libFuzzer then saves the input as a crash).
[[noreturn]] inline void Fail(const std::string& what) {
  std::fprintf(stderr, "fuzz rule broken: %s\n", what.c_str());
  std::fflush(stderr);
  __builtin_trap();
}

inline void Require(bool ok, const std::string& what) {
  if (!ok) Fail(what);
}

inline void RequireFinite(double v, const std::string& what) {
  if (!std::isfinite(v)) Fail("accepted result holds a non-finite " + what);
}

template <typename Derived>
void RequireFinite(const Eigen::DenseBase<Derived>& m, const std::string& what) {
  if (!m.allFinite()) Fail("accepted result holds a non-finite " + what);
}

/// Runs read(); a fusemap::Error is an accepted answer (returns false), any other exception
/// breaks the rule. Returns true when read() returned normally (the caller checks the result).
template <typename F>
bool TypedErrorOrResult(F&& read) {
  try {
    read();
    return true;
  } catch (const Error&) {
    return false;
  } catch (const std::exception& e) {
    Fail(std::string("exception that is not a fusemap::Error: ") + e.what());
  } catch (...) {
    Fail("exception that is not a std::exception");
  }
}

/// One folder per fuzzing process under $TMPDIR (or /tmp), removed when the process exits.
class ProcessTempDir {
 public:
  static const std::filesystem::path& Get() {
    static ProcessTempDir dir;
    return dir.path_;
  }
  ~ProcessTempDir() {
    std::error_code ec;
    std::filesystem::remove_all(path_, ec);
  }

 private:
  ProcessTempDir() {
    const char* tmp = std::getenv("TMPDIR");
    std::string pattern = std::string(tmp && *tmp ? tmp : "/tmp") + "/fusemap-fuzz-XXXXXX";
    if (!::mkdtemp(pattern.data())) Fail("cannot create a temporary folder");
    path_ = pattern;
  }
  std::filesystem::path path_;
};

/// Writes `bytes` to `name` inside the process's temporary folder (sub-folders created) and
/// returns the file's path.
inline std::string WriteTempFile(const std::string& name, std::string_view bytes) {
  const std::filesystem::path path = ProcessTempDir::Get() / name;
  std::error_code ec;
  std::filesystem::create_directories(path.parent_path(), ec);
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  out.close();
  if (!out) Fail("cannot write " + path.string());
  return path.string();
}

inline std::string TempInput(const uint8_t* data, size_t size, const std::string& name) {
  return WriteTempFile(name, std::string_view(reinterpret_cast<const char*>(data), size));
}

inline std::string_view AsText(const uint8_t* data, size_t size) {
  return {reinterpret_cast<const char*>(data), size};
}

/// The parts of a multi-file input: `text` cut at each line "----" (at most `max_parts` parts,
/// the last one keeps the rest). Absent parts are absent from the result.
inline std::vector<std::string_view> SplitParts(std::string_view text, size_t max_parts) {
  constexpr std::string_view kSep = "\n----\n";
  std::vector<std::string_view> parts;
  while (parts.size() + 1 < max_parts) {
    const size_t at = text.find(kSep);
    if (at == std::string_view::npos) break;
    parts.push_back(text.substr(0, at + 1));  // the part keeps its last newline
    text.remove_prefix(at + kSep.size());
  }
  parts.push_back(text);
  return parts;
}

/// An empty folder `name` in the process's temporary folder (emptied on every call): the folder
/// readers' input of one run.
inline std::filesystem::path FreshTempFolder(const std::string& name) {
  const std::filesystem::path dir = ProcessTempDir::Get() / name;
  std::error_code ec;
  std::filesystem::remove_all(dir, ec);
  std::filesystem::create_directories(dir, ec);
  if (ec) Fail("cannot create " + dir.string());
  return dir;
}

/// A file-name stem from fuzz bytes: letters, digits, '.', '_' and '-' only, at most 40
/// characters; "x" when nothing usable is left, so that the name always is a plain file name.
inline std::string SafeStem(std::string_view raw) {
  std::string out;
  for (char c : raw) {
    const bool ok = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') ||
                    c == '.' || c == '_' || c == '-';
    if (ok && out.size() < 40) out += c;
  }
  if (out.empty() || out == "." || out == "..") out = "x";
  return out;
}

}  // namespace fusemap::fuzz
