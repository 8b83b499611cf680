#!/usr/bin/env bash
# Long drives: peak memory and cost per scan of `fusemap run` on a simulated city drive as long as
# KITTI 00 (about 4541 scans) and on one ten times as long (about 45,000 scans).
#
#   bench/scale/run.sh BUILD_DIR [WORK_DIR]
#
# The drives (32-beam lidar at 1 deg, seed 1) are simulated once into WORK_DIR (default
# ${TMPDIR:-/tmp}/fusemap-scale) and reused while their configuration is unchanged; the short one
# takes about 0.6 GB, the long one about 6 GB. Each run is timed by /usr/bin/time -v. Printed: peak
# RSS, wall time, front-end time per scan in the first and last tenth (from DIR/timing.csv when
# the run writes it, header scan,keyframes,frontend_s,backend_s) and APE per km, then the targets.
# FUSEMAP_SCALE_ONLY=short skips the long drive; FUSEMAP_SCALE_SHORT_M sets the short route length.
# FUSEMAP_SCALE_COLD=1 (root only) empties the page cache before each run, so that both drives are
# read from disk: otherwise the short one (0.6 GB) is usually still cached from its simulation or
# an earlier run and the long one (10 GB) is not, which makes the ratio of their times unfair.
set -euo pipefail
build_dir="${1:?usage: bench/scale/run.sh BUILD_DIR [WORK_DIR]}"
work_dir="${2:-${TMPDIR:-/tmp}/fusemap-scale}"
fusemap="$build_dir/apps/fusemap"
[[ -x "$fusemap" ]] || { echo "run.sh: $fusemap not built" >&2; exit 1; }
[[ -x /usr/bin/time ]] || { echo "run.sh: /usr/bin/time missing (Debian package 'time')" >&2; exit 1; }
mkdir -p "$work_dir"

# About 0.83 m per sweep in this city: 3730 m is close to 4541 sweeps.
short_m="${FUSEMAP_SCALE_SHORT_M:-3730}"
long_m=$(python3 -c "print('%g' % (10 * float('$short_m')))")

write_config() {  # LENGTH_M FILE
  cat >"$2" <<EOF
seed: 1
city:
  length_m: $1
  grid_blocks: 8
lidar:
  beams: 32
  azimuth_res_deg: 1.0
EOF
}

simulate() {  # NAME LENGTH_M
  local dir="$work_dir/$1"
  write_config "$2" "$work_dir/$1.yaml"
  if [[ -f "$dir/.complete" ]] && cmp -s "$work_dir/$1.yaml" "$dir/.complete"; then
    echo "== $1: cached drive in $dir"
    return
  fi
  echo "== $1: simulating ${2} m into $dir"
  rm -rf "$dir"
  local t0=$SECONDS
  "$fusemap" sim --out "$dir" --config "$work_dir/$1.yaml" --json >"$work_dir/$1.sim.json"
  cp "$work_dir/$1.yaml" "$dir/.complete"
  echo "   simulated in $((SECONDS - t0)) s, $(du -sh "$dir" | cut -f1)"
}

summarize() {  # NAME OUT_DIR TIME_LOG
  python3 - "$1" "$2" "$3" "$work_dir/$1.sim.json" <<'EOF'
import csv, json, os, sys
name, out, tlog, simj = sys.argv[1:5]
rss_kb, wall = None, None
for line in open(tlog):
    line = line.strip()
    if line.startswith("Maximum resident set size"):
        rss_kb = int(line.split(":")[-1])
    if line.startswith("Elapsed (wall clock) time"):
        parts = line.split(": ", 1)[1].split(":")
        wall = sum(float(p) * 60 ** i for i, p in enumerate(reversed(parts)))
sim = json.load(open(simj))
km = sim.get("path_length_m", 0.0) / 1000.0
res = {"name": name, "rss_mib": rss_kb / 1024 if rss_kb else None, "wall_s": wall, "km": km}
rep_path = os.path.join(out, "report.json")
if os.path.exists(rep_path):
    rep = json.load(open(rep_path))
    ev = rep.get("evaluation", {}).get("keyframes_optimized", {})
    if ev.get("available"):
        res["ape_m"] = ev["ape_rmse_se3_aligned"]
        res["ape_per_km"] = ev["ape_rmse_se3_aligned"] / km if km > 0 else None
    res["scans"] = rep.get("counts", {}).get("scans")
    res["keyframes"] = rep.get("counts", {}).get("keyframes")
    res["timings"] = rep.get("timings_s")
else:
    res["note"] = "no report.json (run failed?)"
tpath = os.path.join(out, "timing.csv")
if os.path.exists(tpath):
    rows = list(csv.DictReader(open(tpath)))
    n = len(rows)
    if n >= 10:
        tenth = n // 10
        fe = [float(r["frontend_s"]) for r in rows]
        res["frontend_ms_first_tenth"] = 1e3 * sum(fe[:tenth]) / tenth
        res["frontend_ms_last_tenth"] = 1e3 * sum(fe[-tenth:]) / tenth
        be = [float(r["backend_s"]) for r in rows]
        res["backend_ms_first_tenth"] = 1e3 * sum(be[:tenth]) / tenth
        res["backend_ms_last_tenth"] = 1e3 * sum(be[-tenth:]) / tenth
else:
    res["timing_csv"] = "absent: per-scan front-end figures need DIR/timing.csv"
print(json.dumps(res))
EOF
}

run_one() {  # NAME
  local drive out
  drive=$(python3 -c "import json; print(json.load(open('$work_dir/$1.sim.json'))['drive_dir'])" 2>/dev/null ||
    find "$work_dir/$1" -maxdepth 2 -name '*_extract' -type d | head -1)
  out="$work_dir/$1.out"
  echo "== $1: fusemap run $drive"
  if [[ "${FUSEMAP_SCALE_COLD:-0}" == "1" ]]; then
    sync
    echo 3 >/proc/sys/vm/drop_caches || { echo "run.sh: FUSEMAP_SCALE_COLD=1 needs root" >&2; exit 1; }
  fi
  local status=0
  /usr/bin/time -v "$fusemap" run "$drive" --out "$out" 2>"$work_dir/$1.time.log" >"$work_dir/$1.run.log" ||
    status=$?
  [[ $status -eq 0 ]] || echo "   fusemap run exited with $status (see $work_dir/$1.time.log)"
  summarize "$1" "$out" "$work_dir/$1.time.log" | tee "$work_dir/$1.result.json"
}

simulate short "$short_m"
run_one short
if [[ "${FUSEMAP_SCALE_ONLY:-}" != "short" ]]; then
  simulate long "$long_m"
  run_one long
fi

python3 - "$work_dir" <<'EOF'
import json, os, sys
w = sys.argv[1]
r = {n: json.load(open(os.path.join(w, n + ".result.json")))
     for n in ("short", "long") if os.path.exists(os.path.join(w, n + ".result.json"))}
def fmt(v, f="%.1f"):
    return "n/a" if v is None else f % v
print("\n%-6s %8s %9s %9s %7s %10s %10s %9s" % ("drive", "km", "RSS_MiB", "wall_s", "kf",
      "fe_ms_1st", "fe_ms_last", "APE_m/km"))
for n, x in r.items():
    print("%-6s %8s %9s %9s %7s %10s %10s %9s" % (n, fmt(x.get("km"), "%.2f"), fmt(x.get("rss_mib"), "%.0f"),
          fmt(x.get("wall_s")), x.get("keyframes", "n/a"), fmt(x.get("frontend_ms_first_tenth"), "%.2f"),
          fmt(x.get("frontend_ms_last_tenth"), "%.2f"), fmt(x.get("ape_per_km"), "%.3f")))
def check(what, ok):
    print("  %-58s %s" % (what, "n/a" if ok is None else ("ok" if ok else "NOT MET")))
s, l = r.get("short", {}), r.get("long", {})
print("targets:")
check("short: peak RSS <= 2 GiB", None if s.get("rss_mib") is None else s["rss_mib"] <= 2048)
check("long: peak RSS <= 4 GiB", None if l.get("rss_mib") is None else l["rss_mib"] <= 4096)
check("long: wall time <= 12 x short",
      None if not (s.get("wall_s") and l.get("wall_s")) else l["wall_s"] <= 12 * s["wall_s"])
fe1, fe2 = l.get("frontend_ms_first_tenth"), l.get("frontend_ms_last_tenth")
check("long: front end per scan, last tenth within 20 % of the first",
      None if fe1 is None or fe2 is None else fe2 <= 1.2 * fe1)
check("long: APE per km no worse than short",
      None if s.get("ape_per_km") is None or l.get("ape_per_km") is None
      else l["ape_per_km"] <= s["ape_per_km"])
print("(machine shared with other builds: wall times are noisy)")
EOF
