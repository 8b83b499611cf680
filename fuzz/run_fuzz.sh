#!/usr/bin/env bash
# Runs every fuzz target of BUILD_DIR for SECONDS each (one process, one job) on its corpus:
# BUILD_DIR/fuzz-corpus/<target> (grows across runs, never committed), the generated seeds
# BUILD_DIR/fuzz-seeds/<target> and the hand-written ones fuzz/seeds/<target>. Prints per target
# the executions and the crashes (inputs saved under BUILD_DIR/fuzz-artifacts/); exits non-zero
# when any target found one.
#
#   fuzz/run_fuzz.sh BUILD_DIR SECONDS [TARGET...]      (default: every fuzz_* of BUILD_DIR/fuzz)
# FUZZ_TIMEOUT (s, default 10) is the per-input limit above which an input counts as a hang.
# FUZZ_KEEP_GOING=1 runs each target in libFuzzer's fork mode, which goes on after a crash (and
# counts every crashing input) instead of stopping at the first.
# FUZZ_RUNS=N (CI): instead of SECONDS of fuzzing, every seed input replayed once and then N
# mutations from libFuzzer's seed 1: the same executions on every machine, so a failure is a
# regression of the code, not the luck of a slower or faster run.
# Each target process keeps its input files in a folder of its own under $TMPDIR (default
# /dev/shm when writable, else /tmp).
set -uo pipefail
build=${1:?usage: run_fuzz.sh BUILD_DIR SECONDS [TARGET...]}
seconds=${2:?usage: run_fuzz.sh BUILD_DIR SECONDS [TARGET...]}
shift 2
root=$(cd "$(dirname "$0")/.." && pwd)
timeout_s=${FUZZ_TIMEOUT:-10}
# The targets that take a path write every input to a file: in memory that is ~6x the
# executions of a busy disk.
if [[ -z ${TMPDIR:-} && -d /dev/shm && -w /dev/shm ]]; then export TMPDIR=/dev/shm; fi

targets=("$@")
if [[ ${#targets[@]} -eq 0 ]]; then
  for exe in "$build"/fuzz/fuzz_*; do
    name=$(basename "$exe")
    name=${name#fuzz_}
    [[ -x $exe && $name != make_seed_bag ]] && targets+=("$name")
  done
fi
if [[ ${#targets[@]} -eq 0 ]]; then
  echo "run_fuzz: no fuzz targets in $build/fuzz" >&2
  exit 1
fi

logs=$build/fuzz-logs
mkdir -p "$logs"
failed=0
printf '%-18s %8s %12s %8s\n' target seconds executions crashes
for name in "${targets[@]}"; do
  exe=$build/fuzz/fuzz_$name
  corpus=$build/fuzz-corpus/$name
  artifacts=$build/fuzz-artifacts/$name
  mkdir -p "$corpus" "$artifacts"
  dirs=("$corpus")
  [[ -d $build/fuzz-seeds/$name ]] && dirs+=("$build/fuzz-seeds/$name")
  [[ -d $root/fuzz/seeds/$name ]] && dirs+=("$root/fuzz/seeds/$name")
  before=$(find "$artifacts" -type f | wc -l)
  mode=()
  [[ ${FUZZ_KEEP_GOING:-0} == 1 ]] && mode=(-fork=1 -ignore_crashes=1 -ignore_timeouts=1 -ignore_ooms=1)
  budget=(-max_total_time="$seconds")
  if [[ -n ${FUZZ_RUNS:-} ]]; then
    runs=$FUZZ_RUNS
    # Each bag_read input opens a bag through rosbag_storage (about a second under load).
    [[ $name == bag_read ]] && runs=$(( FUZZ_RUNS < 20 ? FUZZ_RUNS : 20 ))
    # Each rosbag2_bag input writes and opens an sqlite3 bag (~0.1 s under load).
    [[ $name == rosbag2_bag ]] && runs=$(( FUZZ_RUNS < 100 ? FUZZ_RUNS : 100 ))
    budget=(-seed=1 -runs="$runs")
  fi
  # The outer timeout only guards against a target that ignores -max_total_time.
  timeout $((seconds + 600)) "$exe" "${mode[@]}" "${budget[@]}" -timeout="$timeout_s" \
    -rss_limit_mb=2048 -print_final_stats=1 -artifact_prefix="$artifacts/" "${dirs[@]}" \
    > "$logs/$name.log" 2>&1
  rc=$?
  execs=$(grep -o 'stat::number_of_executed_units: *[0-9]*' "$logs/$name.log" | grep -o '[0-9]*$' | tail -1)
  if [[ -z $execs ]]; then  # a crash ends the run before the final stats
    execs=$(grep -oE '^#[0-9]+' "$logs/$name.log" | tr -d '#' | sort -n | tail -1)
  fi
  crashes=$(( $(find "$artifacts" -type f | wc -l) - before ))
  if [[ $rc -ne 0 && $crashes -eq 0 ]]; then crashes=1; fi
  printf '%-18s %8s %12s %8s\n' "$name" "$seconds" "${execs:-0}" "$crashes"
  if [[ $crashes -ne 0 ]]; then
    failed=1
    echo "  exit code $rc; log: $logs/$name.log; inputs: $artifacts/" >&2
    grep -m 3 -E '^==[0-9]+== ?ERROR|fuzz rule broken|runtime error:' "$logs/$name.log" | sed 's/^/  /' >&2
  fi
done
exit $failed
