// `fusemap report DIR`: (re)makes DIR/report.html and DIR/plots/ from a finished run.
#include <fmt/core.h>

#include <filesystem>

#include "commands.h"
#include "html_report.h"

namespace fusemap::app {

int RunReport(const ReportOptions& options) {
  WriteHtmlReport(options.out_dir);
  fmt::print("{}\n", (std::filesystem::path(options.out_dir) / "report.html").string());
  return 0;
}

}  // namespace fusemap::app
