#!/usr/bin/env bash
# The PCL comparison as a job of its own (not in CI): installs PCL (~1.3 GB, a few minutes),
# configures BUILD_DIR with FUSEMAP_PCL_BENCH=ON, builds pcl_bench (~1.5 GB of compiler memory)
# and runs it. Extra arguments go to pcl_bench (e.g. --ouster-every 10, --no-gicp).
#
#   bench/pcl/run.sh [BUILD_DIR] [pcl_bench arguments ...]
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
root="$here/../.."
build_dir="${1:-build}"
shift || true
FUSEMAP_WITH_PCL=1 bash "$root/scripts/install-deps.sh"
cmake -S "$root" -B "$build_dir" -DCMAKE_BUILD_TYPE=Release -DFUSEMAP_PCL_BENCH=ON > /dev/null
cmake --build "$build_dir" -j "$(nproc)" --target pcl_bench
"$build_dir/bench/pcl_bench" "$@"
