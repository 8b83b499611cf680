#!/usr/bin/env bash
# Builds the generated part of the fuzz seed corpus in BUILD_DIR/fuzz-seeds/<target>/ from small
# slices of the shared data sets (../shared/data beside the source tree; absent data is skipped)
# and from the seed bags of fuzz_make_seed_bag. Nothing here is kept in the repository; the
# hand-written seeds are fuzz/seeds/<target>/.
#
#   fuzz/seed_corpus.sh BUILD_DIR [DATA_DIR]
set -euo pipefail
build=${1:?usage: seed_corpus.sh BUILD_DIR [DATA_DIR]}
root=$(cd "$(dirname "$0")/.." && pwd)
data=${2:-$root/../shared/data}
out=$build/fuzz-seeds
rm -rf "$out"
mkdir -p "$out"

seed() {  # seed TARGET NAME: stdin -> out/TARGET/NAME
  mkdir -p "$out/$1"
  cat > "$out/$1/$2"
}
have() { [[ -e "$data/$1" ]]; }

if have posegraph; then
  # The first vertices of each small graph with the edges among them.
  for g in tinyGrid3D smallGrid3D sphere2500 parking-garage; do
    [[ -f "$data/posegraph/$g.g2o" ]] || continue
    awk -v n=6 '$1 ~ /^VERTEX/ && $2 < n { print; next }
                $1 ~ /^EDGE/ && $2 < n && $3 < n { print }' "$data/posegraph/$g.g2o" \
      | seed g2o "$g.g2o"
  done
fi

if have trajectories; then
  for f in "$data"/trajectories/*.txt; do
    head -n 12 "$f" | seed tum "$(basename "$f")"
  done
fi
if have euroc/V1_01_easy/V1_01_easy_groundtruth_200hz_tum.txt; then
  head -n 8 "$data/euroc/V1_01_easy/V1_01_easy_groundtruth_200hz_tum.txt" | seed tum euroc_gt_tum.txt
fi
if have kitti/odometry/poses/00.txt; then
  head -n 6 "$data/kitti/odometry/poses/00.txt" | seed kitti_poses 00.txt
fi

oxts=$data/kitti/2011_09_26/2011_09_26_drive_0048_sync/oxts
if [[ -d $oxts ]]; then
  for k in 0000000000 0000000010; do
    [[ -f $oxts/data/$k.txt ]] && seed oxts "$k.txt" < "$oxts/data/$k.txt"
  done
  head -n 6 "$oxts/timestamps.txt" | seed kitti_timestamps oxts_timestamps.txt
fi
oxts00=$data/kitti/2011_10_03/2011_10_03_drive_0027_sync/oxts
if [[ -f $oxts00/data/0000000000.txt ]]; then
  seed oxts seq00_0000000000.txt < "$oxts00/data/0000000000.txt"
fi

euroc=$data/euroc/V1_01_easy
if [[ -d $euroc ]]; then
  head -n 12 "$euroc/mav0/imu0/data.csv" | seed euroc_imu data.csv
  head -n 6 "$euroc/V1_01_easy_groundtruth_20hz_openvins.csv" | seed euroc_gt openvins.csv
  seed imu_noise_yaml sensor.yaml < "$euroc/mav0/imu0/sensor.yaml"
fi

velo=$data/kitti/2011_09_26/2011_09_26_drive_0048_sync/velodyne_points/data
if [[ -f $velo/0000000000.bin ]]; then
  head -c 256 "$velo/0000000000.bin" | seed velodyne sweep_16_points.bin
fi

# PCD files cut to their first points (header rewritten for the new count), and a binary PLY of
# the same points.
if have lidar; then
  python3 - "$data" "$out" <<'PY'
import os, re, struct, sys
data, out = sys.argv[1], sys.argv[2]
keep = 5
os.makedirs(f"{out}/pcd", exist_ok=True)
os.makedirs(f"{out}/ply", exist_ok=True)
for rel in ["lidar/scan_pair_hdl/251370668.pcd", "lidar/scan_pair_sad/first.pcd"]:
    path = f"{data}/{rel}"
    if not os.path.exists(path):
        continue
    raw = open(path, "rb").read()
    end = raw.index(b"\nDATA ") + 1
    end = raw.index(b"\n", end) + 1
    header = raw[:end].decode()
    sizes = [int(s) for s in re.search(r"^SIZE (.*)$", header, re.M).group(1).split()]
    counts = re.search(r"^COUNT (.*)$", header, re.M)
    counts = [int(c) for c in counts.group(1).split()] if counts else [1] * len(sizes)
    record = sum(s * c for s, c in zip(sizes, counts))
    header = re.sub(r"^(WIDTH|POINTS) \d+$", lambda m: f"{m.group(1)} {keep}", header, flags=re.M)
    body = raw[end:end + keep * record]
    name = os.path.basename(path)
    open(f"{out}/pcd/{name}", "wb").write(header.encode() + body)
    if rel.endswith("251370668.pcd"):  # x y z intensity float32: the same bytes as a PLY body
        ply = ("ply\nformat binary_little_endian 1.0\nelement vertex %d\nproperty float x\n"
               "property float y\nproperty float z\nproperty float intensity\nend_header\n" % keep)
        open(f"{out}/ply/{name[:-4]}.ply", "wb").write(ply.encode() + body)
PY
fi

# Configurations of the repository itself.
for y in "$root"/bench/kitti00/*.yaml; do
  [[ -f $y ]] || continue
  case $(basename "$y") in
    sim.yaml) seed sim_config sim.yaml < "$y" ;;
    *) seed pipeline_config "$(basename "$y")" < "$y" ;;
  esac
done

# Small bags written with rosbag_storage (fuzz/make_seed_bag.cpp).
if [[ -x $build/fuzz/fuzz_make_seed_bag ]]; then
  mkdir -p "$out/bag_read" "$out/bag_validate"
  "$build/fuzz/fuzz_make_seed_bag" "$out/bag_read"
  cp "$out"/bag_read/*.bag "$out/bag_validate/"
fi

for d in "$out"/*/; do
  echo "seed_corpus: $(basename "$d"): $(ls "$d" | wc -l) files"
done
