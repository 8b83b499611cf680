// What `fusemap run` and `fusemap demo` print about a pipeline run: the summary, the
// evaluation, the ablation table, and the progress bar on stderr.
#pragma once
#include <cstdio>
#include <nlohmann/json.hpp>

#include "fusemap/pipeline/run.h"

namespace fusemap::app {

/// "[#####.....] 120/1500 scans  80.1 scans/s  ETA 17 s  60 key frames  2 loops" on stderr.
void PrintProgressBar(const pipeline::Progress& p);
/// Counts, timings, last solve, evaluation and notes.
void PrintRunSummary(std::FILE* out, const pipeline::RunResult& r);
/// One row per ablation variant: factors, loops, APE / RPE, back-end time.
void PrintAblationTable(std::FILE* out, const pipeline::RunResult& r);
nlohmann::json RunSummaryJson(const pipeline::RunResult& r);

}  // namespace fusemap::app
