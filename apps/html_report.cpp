#include "html_report.h"

#include <fcntl.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <string>
#include <vector>

#include "fusemap/core/error.h"
#include "fusemap_report_script.h"  // generated: kFusemapReportScript

extern char** environ;

namespace fusemap::app {
namespace {

constexpr const char* kPython = "/usr/bin/python3";
constexpr const char* kInstallHint = "install python3-matplotlib (scripts/install-deps.sh)";

// The script in a private temporary file, removed when this goes out of scope.
class TempScript {
 public:
  TempScript() {
    std::string name =
        (std::filesystem::temp_directory_path() / "fusemap_report_XXXXXX.py").string();
    std::vector<char> buf(name.begin(), name.end());
    buf.push_back('\0');
    const int fd = ::mkstemps(buf.data(), 3);
    if (fd < 0) throw Error("fusemap report: cannot create a temporary file: " + Errno());
    path_ = buf.data();
    const std::string text = kFusemapReportScript;
    size_t done = 0;
    while (done < text.size()) {
      const ssize_t n = ::write(fd, text.data() + done, text.size() - done);
      if (n < 0 && errno == EINTR) continue;
      if (n <= 0) {
        const std::string why = Errno();
        ::close(fd);
        throw Error("fusemap report: cannot write " + path_ + ": " + why);
      }
      done += static_cast<size_t>(n);
    }
    if (::close(fd) != 0) throw Error("fusemap report: cannot write " + path_ + ": " + Errno());
  }
  ~TempScript() { ::unlink(path_.c_str()); }
  TempScript(const TempScript&) = delete;
  TempScript& operator=(const TempScript&) = delete;
  const std::string& path() const { return path_; }

 private:
  static std::string Errno() { return std::strerror(errno); }
  std::string path_;
};

struct ChildResult {
  int status = 0;
  std::string output;  ///< stdout and stderr, interleaved
};

// Runs argv[0] with the arguments (no shell) and collects what it writes.
ChildResult Spawn(const std::vector<std::string>& args) {
  int fds[2];
  if (::pipe2(fds, O_CLOEXEC) != 0)
    throw Error(std::string("fusemap report: pipe: ") + std::strerror(errno));
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_addopen(&actions, STDIN_FILENO, "/dev/null", O_RDONLY, 0);
  posix_spawn_file_actions_adddup2(&actions, fds[1], STDOUT_FILENO);
  posix_spawn_file_actions_adddup2(&actions, fds[1], STDERR_FILENO);
  std::vector<char*> argv;
  for (const std::string& a : args) argv.push_back(const_cast<char*>(a.c_str()));
  argv.push_back(nullptr);
  pid_t pid = 0;
  const int rc = ::posix_spawn(&pid, argv[0], &actions, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&actions);
  ::close(fds[1]);
  if (rc != 0) {
    ::close(fds[0]);
    throw Error(std::string("fusemap report: cannot run ") + argv[0] + ": " + std::strerror(rc) +
                "; " + kInstallHint);
  }
  ChildResult r;
  char buf[4096];
  for (;;) {
    const ssize_t n = ::read(fds[0], buf, sizeof buf);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) break;
    r.output.append(buf, static_cast<size_t>(n));
  }
  ::close(fds[0]);
  while (::waitpid(pid, &r.status, 0) < 0) {
    if (errno != EINTR)
      throw Error(std::string("fusemap report: waitpid: ") + std::strerror(errno));
  }
  return r;
}

std::string Trim(std::string s) {
  while (!s.empty() && (s.back() == '\n' || s.back() == '\r' || s.back() == ' ')) s.pop_back();
  return s;
}

// The script's last line (its message; a Python traceback ends with the exception).
std::string LastLine(const std::string& text) {
  const std::string t = Trim(text);
  const size_t nl = t.rfind('\n');
  return nl == std::string::npos ? t : t.substr(nl + 1);
}

}  // namespace

void WriteHtmlReport(const std::string& out_dir) {
  if (::access(kPython, X_OK) != 0)
    throw Error(std::string("fusemap report: ") + kPython + " not found; " + kInstallHint);
  const TempScript script;
  const ChildResult r = Spawn({kPython, script.path(), out_dir});
  if (WIFEXITED(r.status) && WEXITSTATUS(r.status) == 0) return;
  std::string message = LastLine(r.output);
  const std::string prefix = "fusemap report: ";
  if (message.rfind(prefix, 0) == 0) message = message.substr(prefix.size());
  if (!WIFEXITED(r.status)) {
    throw Error("fusemap report: python3 ended by signal " + std::to_string(WTERMSIG(r.status)) +
                (message.empty() ? "" : ": " + message));
  }
  const int code = WEXITSTATUS(r.status);
  if (code == 2 || code == 3) throw Error("report: " + message);
  throw Error("report: python3 failed (exit code " + std::to_string(code) + ")" +
              (message.empty() ? "" : ": " + message));
}

}  // namespace fusemap::app
