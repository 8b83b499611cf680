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

# Synthetic seeds of the folder and ROS 2 targets (their input layouts are in the targets'
# sources): small scan folders and KITTI sequences, a bag's metadata.yaml, CDR messages, direct
# PointCloud2 fields and whole ROS 2 bags.
python3 - "$out" <<'PY'
import os, struct, sys
out = sys.argv[1]
def seed(target, name, data):
    os.makedirs(f"{out}/{target}", exist_ok=True)
    open(f"{out}/{target}/{name}", "wb").write(data if isinstance(data, bytes) else data.encode())
sep = b"\n----\n"
xyzi = struct.pack("<8f", 1, 2, 3, 0.5, 4, 5, 6, 1)  # two KITTI .bin points
pcd = (b"# .PCD v0.7\nVERSION 0.7\nFIELDS x y z intensity\nSIZE 4 4 4 4\nTYPE F F F F\n"
       b"COUNT 1 1 1 1\nWIDTH 2\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS 2\nDATA ascii\n"
       b"1 2 3 4\n5 6 7 8\n")
ply = (b"ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\nproperty float y\n"
       b"property float z\nend_header\n1 2 3\n4 5 6\n")
seed("scan_folder", "pcd_times_txt", b"p-r a b" + sep + b"0.0\n0.1\n" + sep + pcd)
seed("scan_folder", "ply_seconds_names", b"lS- 1.5 2.5 10" + sep + sep + ply)
seed("scan_folder", "bin_nanosecond_names",
     b"bv- 1600000000000000000 1600000000100000000" + sep + sep + xyzi)
seed("scan_folder", "bin_times_beside", b"bsd 000000 000001" + sep + b"1.0\n2.0\n" + sep + xyzi +
     sep + xyzi[:16])

tr = "0 -1 0 0.01 0 0 -1 -0.07 1 0 0 -0.27"
calib = f"P0: 1 0 0 0 0 1 0 0 0 0 1 0\nTr: {tr}\n".encode()
poses = b"1 0 0 0 0 1 0 0 0 0 1 0\n1 0 0 0.5 0 1 0 0 0 0 1 0\n"
seed("kitti_sequence", "two_with_poses", b"2g" + sep + calib + sep + b"0.0\n0.1\n" + sep + poses +
     sep + xyzi)
seed("kitti_sequence", "one_no_poses", b"1" + sep + calib + sep + b"0.0\n" + sep + sep + xyzi)

meta = """rosbag2_bagfile_information:
  version: 5
  storage_identifier: sqlite3
  duration:
    nanoseconds: 100000000
  starting_time:
    nanoseconds_since_epoch: 1600000000000000000
  message_count: 2
  topics_with_message_count:
    - topic_metadata:
        name: /imu
        type: sensor_msgs/msg/Imu
        serialization_format: cdr
        offered_qos_profiles: ""
      message_count: 2
  compression_format: ""
  compression_mode: ""
  relative_file_paths:
    - rosbag2_0.db3
"""
seed("rosbag2_metadata", "one_topic.yaml", meta)
seed("rosbag2_metadata", "two_files.yaml", meta.replace("    - rosbag2_0.db3\n",
                                                         "    - rosbag2_0.db3\n    - bag_0.db3\n"))

class Cdr:  # plain CDR, little endian
    def __init__(self):
        self.b = bytearray(b"\x00\x01\x00\x00")
    def put(self, fmt, v):
        n = struct.calcsize(fmt)
        while (len(self.b) - 4) % n:
            self.b.append(0)
        self.b += struct.pack("<" + fmt, v)
    def string(self, s):
        self.put("I", len(s) + 1)
        self.b += s.encode() + b"\x00"
    def header(self, sec, nsec, frame):
        self.put("i", sec); self.put("I", nsec); self.string(frame)
    def f64s(self, vals):
        for v in vals:
            self.put("d", v)
def imu(t):
    w = Cdr(); w.header(1600000000 + t // 10, (t % 10) * 100000000, "imu")
    w.f64s([0, 0, 0, 1] + [0] * 9 + [0.01, 0.02, 0.03] + [0] * 9 + [0.1, 0.2, 9.8] + [0] * 9)
    return bytes(w.b)
def odom(t):
    w = Cdr(); w.header(1600000000, t * 100000000, "odom"); w.string("base")
    w.f64s([0] * 7 + [0] * 36 + [1.5, 0, 0, 0, 0, 0.1] + [0] * 36)
    return bytes(w.b)
def twist(t):
    w = Cdr(); w.header(1600000000, t * 100000000, "base"); w.f64s([1.5, 0, 0, 0, 0, 0.1])
    return bytes(w.b)
def twist_cov(t):
    w = Cdr(); w.header(1600000000, t * 100000000, "base")
    w.f64s([1.5, 0, 0, 0, 0, 0.1] + [0] * 36)
    return bytes(w.b)
def fix(t, cov=(1, 0, 0, 0, 1, 0, 0, 0, 4)):
    w = Cdr(); w.header(1600000000, t * 100000000, "gps")
    w.put("b", 0); w.put("H", 1); w.f64s([48.1, 11.5, 520.0])
    w.f64s(cov); w.put("B", 2)
    return bytes(w.b)
def cloud(t):
    w = Cdr(); w.header(1600000000, t * 100000000, "lidar")
    w.put("I", 1); w.put("I", 2)
    fields = [("x", 0, 7), ("y", 4, 7), ("z", 8, 7), ("intensity", 12, 7), ("ring", 16, 4),
              ("time", 20, 7)]
    w.put("I", len(fields))
    for name, off, dt in fields:
        w.string(name); w.put("I", off); w.put("B", dt); w.put("I", 1)
    w.put("B", 0); w.put("I", 24); w.put("I", 48)
    data = struct.pack("<4fH2xf", 1, 2, 3, 10, 5, 0.0) + struct.pack("<4fH2xf", 4, 5, 6, 20, 7, 0.05)
    w.put("I", len(data)); w.b += data; w.put("B", 1)
    return bytes(w.b)
for kind, (name, make) in enumerate([("imu", imu), ("odometry", odom), ("twist", twist),
                                     ("twist_cov", twist_cov), ("fix", fix), ("cloud", cloud)]):
    seed("rosbag2_messages", name, bytes([kind]) + make(1))
seed("rosbag2_messages", "cloud_big_endian", bytes([5]) + b"\x00\x00" + cloud(1)[2:])

# PointCloud2 fields directly: x y z intensity ring time as above, then the same with
# Ouster's uint32 't' nanoseconds.
def direct(fields, step, data, flags):
    b = bytes([len(fields)])
    for name, off, dt in fields:
        b += bytes([name, off, dt, 1])
    return b + bytes([1, 2, step, 2 * step, 0, flags]) + data
seed("pointcloud2", "velodyne_time",
     direct([(0, 0, 7), (1, 4, 7), (2, 8, 7), (3, 12, 7), (4, 16, 4), (6, 20, 7)], 24,
            struct.pack("<4fH2xf", 1, 2, 3, 10, 5, 0.0) + struct.pack("<4fH2xf", 4, 5, 6, 20, 7, 0.05),
            2))
seed("pointcloud2", "ouster_t",
     direct([(0, 0, 7), (1, 4, 7), (2, 8, 7), (7, 12, 6)], 16,
            struct.pack("<3fI", 1, 2, 3, 0) + struct.pack("<3fI", 4, 5, 6, 50000000), 4))
seed("pointcloud2", "livox_line_offset_time",
     direct([(0, 0, 8), (1, 8, 8), (2, 16, 8), (5, 24, 2), (8, 28, 6)], 32,
            struct.pack("<3dB3xI", 1, 2, 3, 1, 0) + struct.pack("<3dB3xI", 4, 5, 6, 2, 100000), 6))

# Whole ROS 2 bags: flags, then (topic, record time, length, payload) per message.
def bag(flags, msgs):
    b = bytes([flags])
    for topic, t, payload in msgs:
        b += bytes([topic, t]) + struct.pack("<H", len(payload)) + payload
    return b
seed("rosbag2_bag", "all_topics", bag(0, [(0, 0, imu(0)), (0, 1, imu(1)), (1, 0, odom(0)),
                                         (2, 0, fix(0)), (3, 0, cloud(0)), (3, 1, cloud(1))]))
seed("rosbag2_bag", "two_files_twist_record_stamp",
     bag(1 | 2 | 8, [(0, 0, imu(0)), (1, 0, twist(0)), (0, 1, imu(1)), (3, 1, cloud(1))]))
# Off-diagonal covariance at the largest double: cov + cov^T once overflowed to inf.
big = 1.7976931348623157e308
seed("rosbag2_bag", "fix_covariance_near_double_max",
     bag(0, [(2, 0, fix(0, (1, big, 0, big, 1, 0, 0, 0, 1)))]))
seed("rosbag2_bag", "twist_cov", bag(4, [(1, 0, twist_cov(0)), (1, 1, twist_cov(1))]))
PY

for d in "$out"/*/; do
  echo "seed_corpus: $(basename "$d"): $(ls "$d" | wc -l) files"
done
