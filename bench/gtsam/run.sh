#!/usr/bin/env bash
# fusemap (posegraph_bench) and GTSAM 4.3 (the gtsam_pgo reference program in the shared tools
# folder, not a dependency of fusemap) one after the other on the same graphs, medians of 3:
# parking-garage, sphere2500, torus3D, cubicle and a large-noise sphere2500 (noisy_posegraph,
# seed 1). GTSAM's chi^2 is in its own error (SE(3) log), so only its times and iterations are
# comparable; fusemap's and Ceres' chi^2 are g2o's.
#
#   bench/gtsam/run.sh [BUILD_DIR] [GTSAM_PGO]
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
build_dir="${1:-build}"
gtsam="${2:-$here/../../../shared/tools/gtsam-pgo/gtsam_pgo}"
data="${FUSEMAP_DATA_DIR:-$here/../../../shared/data}/posegraph"
noisy="${TMPDIR:-/tmp}/sphere2500-large-noise.g2o"
if [[ ! -x "$gtsam" ]]; then
  echo "gtsam/run.sh: no gtsam_pgo at $gtsam" >&2
  exit 1
fi
"$build_dir/bench/noisy_posegraph" "$data/sphere2500.g2o" "$noisy"

# Median time and the iterations of that run, per method, from gtsam_pgo's lines
# "  LM  run 0: 0.229 s, 6 iterations, final chi2 ...".
gtsam_medians() {
  awk '/ run [0-9]+:/ { m = $1; sub(":", "", $4); t[m] = t[m] " " $4; it[m, $4] = $6 }
       END {
         for (m in t) {
           n = split(t[m], v, " ");
           for (i = 1; i <= n; ++i) for (j = i + 1; j <= n; ++j) if (v[j] + 0 < v[i] + 0) {
             x = v[i]; v[i] = v[j]; v[j] = x }
           med = v[int((n + 1) / 2)];
           printf "GTSAM %s: median %s s, %s iterations\n", m, med, it[m, med]
         }
       }'
}

for g in "$data/parking-garage.g2o" "$data/sphere2500.g2o" "$data/torus3D.g2o" \
         "$data/cubicle.g2o" "$noisy"; do
  echo "== $(basename "$g")"
  "$build_dir/bench/posegraph_bench" --repeats 3 "$g"
  out=$("$gtsam" "$g" 3 2>&1) || true
  echo "$out" | head -1
  echo "$out" | gtsam_medians
done
