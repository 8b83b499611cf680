#!/usr/bin/env bash
# Runs every benchmark program that was built, one after the other (never in parallel: they share
# the two cores), with 5 repetitions and medians for the Google Benchmark ones. The long runs
# (bench/kitti00/run.sh: the 3.7 km KITTI 00 route simulated and mapped three ways, ~10 min) only
# with FUSEMAP_BENCH_LONG=1.
set -euo pipefail
build_dir="${1:-build}"
status=0
for bin in "$build_dir"/bench/*; do
  [[ -x "$bin" && -f "$bin" ]] || continue
  echo "== $(basename "$bin")"
  if "$bin" --help 2>&1 | grep -q -- "--benchmark_filter"; then
    "$bin" --benchmark_repetitions=5 --benchmark_report_aggregates_only=true || status=1
  else
    "$bin" || status=1
  fi
done
# The long drives (simulates ~7 GB, about an hour): only when asked.
if [[ "${FUSEMAP_BENCH_LONG:-0}" == 1 ]]; then
  echo "== scale (long drives)"
  bash "$(dirname "$0")/scale/run.sh" "$build_dir" || status=1
fi
if [[ "${FUSEMAP_BENCH_LONG:-0}" == 1 ]]; then
  echo "== kitti00 (the KITTI 00 route, simulated)"
  bash "$(dirname "$0")/kitti00/run.sh" "$build_dir" || status=1
fi
exit $status
