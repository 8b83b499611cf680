// `fusemap run`: the mapping pipeline with a progress bar (scans/s, ETA) on stderr, a summary
// (and with --ablation the ablation table) on stdout, and report.html made before the run's
// outputs are moved into place.
#include <cstdio>

#include "commands.h"
#include "fusemap/pipeline/config.h"
#include "fusemap/pipeline/run.h"
#include "html_report.h"
#include "run_summary.h"

namespace fusemap::app {

std::string RunInputForms() { return pipeline::AcceptedInputForms(); }

int RunRun(const RunOptions& options) {
  const pipeline::PipelineConfig config = options.config.empty()
                                              ? pipeline::PipelineConfig{}
                                              : pipeline::LoadPipelineConfig(options.config);
  pipeline::ProgressCallback cb;
  if (!options.quiet) cb = PrintProgressBar;
  pipeline::RunOptions run;
  run.ablation = options.ablation;
  run.odometry_path = options.odometry;
  run.reference_path = options.reference;
  if (options.html) run.before_commit = [](const std::string& dir) { WriteHtmlReport(dir); };
  const pipeline::RunResult r =
      pipeline::RunPipeline(config, options.dataset, options.out_dir, cb, run);
  if (options.json) {
    std::printf("%s\n", RunSummaryJson(r).dump(2).c_str());
    return 0;
  }
  PrintRunSummary(stdout, r);
  PrintAblationTable(stdout, r);
  std::printf("outputs in %s (report.json%s)\n", r.out_dir.c_str(),
              options.html ? ", report.html" : "");
  return 0;
}

}  // namespace fusemap::app
