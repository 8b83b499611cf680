#!/usr/bin/env bash
# The KITTI 00 route, simulated once and mapped three ways and as an ablation:
#   bench/kitti00/run.sh BUILD_DIR [WORK_DIR]
# simulates the route of KITTI odometry sequence 00 (poses/00.txt: 4541 scans, 3.7 km, 470 s) with
# sim.yaml into WORK_DIR/drive (default WORK_DIR /tmp/fusemap-kitti00; kept and reused while
# sim.yaml and the pose files are unchanged), then runs `fusemap run` with lidar_imu_loops.yaml,
# all.yaml and lidar_loops.yaml, each under /usr/bin/time -v, and prints one table: APE RMSE of the
# optimized key frames (SE(3)-aligned), RPE of consecutive key frames, key frames, loops, wall
# time and peak RSS; then `fusemap run --ablation` with all.yaml and its rows (APE, chi^2 /
# redundancy and covariance scale per factor type). Needs jq. The data folder is $FUSEMAP_DATA or ../shared/data beside the
# repository.
set -euo pipefail

if [[ $# -lt 1 || $# -gt 2 ]]; then
  echo "usage: $0 BUILD_DIR [WORK_DIR]" >&2
  exit 2
fi
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
repo="$(cd "$here/../.." && pwd)"
fusemap="$(cd "$1" && pwd)/apps/fusemap"
work="${2:-/tmp/fusemap-kitti00}"
data="${FUSEMAP_DATA:-$repo/../shared/data}"
poses="$data/kitti/odometry/poses/00.txt"

[[ -x "$fusemap" ]] || { echo "$0: $fusemap not built" >&2; exit 2; }
[[ -f "$poses" ]] || { echo "$0: $poses not found (set FUSEMAP_DATA)" >&2; exit 2; }
command -v jq > /dev/null || { echo "$0: jq is needed for the table" >&2; exit 2; }
mkdir -p "$work"

# Wall time of /usr/bin/time -v ("h:mm:ss" or "m:ss.ss") in seconds.
seconds() {
  awk -F: '{ if (NF == 3) print $1 * 3600 + $2 * 60 + $3; else print $1 * 60 + $2 }'
}

# The simulated drive, reused while its inputs are the same.
drive_root="$work/drive"
key="$(cat "$here/sim.yaml" "$poses" "$data/kitti/odometry/sequences/00/times.txt" \
  "$data/kitti/odometry/sequences/00/calib.txt" | sha256sum | cut -d' ' -f1)"
if [[ ! -f "$drive_root/.complete" || "$(cat "$drive_root/.complete")" != "$key" ]]; then
  rm -rf "$drive_root"
  echo "== simulating the KITTI 00 route into $drive_root"
  /usr/bin/time -v -o "$work/sim.time" "$fusemap" sim --out "$drive_root" \
    --config "$here/sim.yaml" --trajectory "$poses" --format kitti-poses --json \
    > "$work/sim.json"
  echo "$key" > "$drive_root/.complete"
else
  echo "== reusing the simulated drive in $drive_root"
fi
if [[ -f "$work/sim.time" && -f "$work/sim.json" ]]; then
  echo "   simulated in $(grep 'Elapsed (wall clock)' "$work/sim.time" | awk '{print $NF}' | seconds) s" \
    "(peak RSS $(grep 'Maximum resident' "$work/sim.time" | awk '{print int($NF / 1024)}') MiB):" \
    "$(jq -r '.scans' "$work/sim.json") scans, $(jq -r '.path_length_m | floor' "$work/sim.json") m," \
    "$(jq -r '.bytes / 1e6 | floor' "$work/sim.json") MB"
fi
drive="$(find "$drive_root" -mindepth 2 -maxdepth 2 -type d -name '*_drive_*' | head -n 1)"

rows=()
status=0
for name in lidar_imu_loops all lidar_loops; do
  out="$work/run-$name"
  echo "== fusemap run ($name.yaml)"
  if ! /usr/bin/time -v -o "$work/$name.time" "$fusemap" run "$drive" --out "$out" \
    --config "$here/$name.yaml" > "$work/$name.log" 2>&1; then
    echo "   failed: see $work/$name.log" >&2
    status=1
    continue
  fi
  wall="$(grep 'Elapsed (wall clock)' "$work/$name.time" | awk '{print $NF}' | seconds)"
  rss="$(grep 'Maximum resident set size' "$work/$name.time" | awk '{print $NF}')"
  r="$out/report.json"
  rows+=("$(printf '%-16s %10.3f %9.3f %9d %6d %9.1f %9.0f' "$name" \
    "$(jq '.evaluation.keyframes_optimized.ape_rmse_se3_aligned' "$r")" \
    "$(jq '.evaluation.keyframes_optimized.rpe_rmse_consecutive_se3_aligned' "$r")" \
    "$(jq '.counts.keyframes' "$r")" "$(jq '.counts.loops' "$r")" "$wall" \
    "$(echo "$rss" | awk '{print $1 / 1024}')")")
done

echo
printf '%-16s %10s %9s %9s %6s %9s %9s\n' config "APE SE3 m" "RPE m" keyframes loops "wall s" "RSS MiB"
for row in "${rows[@]}"; do echo "$row"; done

# The ablation: the front end once, the back end on each factor subset (all.yaml otherwise), each
# row's APE and chi^2 / redundancy per factor type (robust; covariance scale after calibration).
out="$work/run-ablation"
echo
echo "== fusemap run --ablation (all.yaml)"
if "$fusemap" run "$drive" --out "$out" --config "$here/all.yaml" --ablation \
  > "$work/ablation.log" 2>&1; then
  jq -r '.ablation[] | [.name, (.keyframes_error.ape_rmse_se3_aligned * 1000 | round / 1000 | tostring),
      (.consistency.by_type | to_entries | map(.key + " " +
        ((.value.robust_chi2_per_redundancy // 0) * 100 | round / 100 | tostring) + " (x" +
        (.value.covariance_scale * 1000 | round / 1000 | tostring) + ")") | join(", "))]
      | join(" | ")' "$out/report.json"
else
  echo "   failed: see $work/ablation.log" >&2
  status=1
fi
exit $status
