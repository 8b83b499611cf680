// Peak memory of reading a ROS 2 bag's lidar messages: bags of 100 and 1000 scans (10 Hz,
// POINTS points each, the fields of an Ouster/Velodyne driver), every scan read through the
// log's loader one after the other. Each read runs in a fresh process (fork + exec of this
// program), whose peak RSS the parent takes from wait4(). Beside it the same read keeping every
// loaded scan, to show what a reader holding the whole bag would need.
//
//   rosbag2_stream_bench [DIR]   (default: a folder under the system temp folder; the bags,
//                                 ~25 MB and ~250 MB, are removed at the end)
#include <fcntl.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <string>
#include <vector>

#include "fusemap/core/error.h"
#include "fusemap/io/rosbag2_reader.h"
#include "ros1_messages.h"
#include "rosbag2_test_writer.h"

namespace fusemap {
namespace {

namespace fs = std::filesystem;

constexpr int kPoints = 10000;

// x y z intensity time (float32 at 0 .. 16), ring (uint16 at 20): a ring of radius 10 m.
sensor_msgs::PointCloud2 Cloud(int k) {
  ros::Time stamp;
  stamp.fromNSec(static_cast<uint64_t>(1'000'000'000'000LL + 100'000'000LL * k));
  std::vector<sensor_msgs::PointField> fields = test::XyziFields();
  fields.push_back(test::Field("time", 16, sensor_msgs::PointField::FLOAT32));
  fields.push_back(test::Field("ring", 20, sensor_msgs::PointField::UINT16));
  sensor_msgs::PointCloud2 c =
      test::Cloud(test::Header(stamp, "lidar"), fields, 24, static_cast<uint32_t>(kPoints));
  for (int p = 0; p < kPoints; ++p) {
    const float a = 6.2831853f * p / kPoints;
    const float v[5] = {10.0f * std::cos(a), 10.0f * std::sin(a), 0.01f * (p % 32), 1.0f * k,
                        0.1f * p / kPoints};
    const auto i = static_cast<uint32_t>(p);
    test::Put(c, i, 0, v);
    test::Put(c, i, 20, static_cast<uint16_t>(p % 32));
  }
  return c;
}

void WriteBag(const fs::path& folder, int scans) {
  test::Rosbag2Writer bag(folder);
  for (int k = 0; k < scans; ++k) {
    const sensor_msgs::PointCloud2 c = Cloud(k);
    bag.Write("/points", "sensor_msgs/msg/PointCloud2",
              static_cast<int64_t>(c.header.stamp.toNSec()), test::ToCdr(c));
  }
}

// The child: reads the bag, loads every scan (keeping them when `hold`), prints the points read.
int ReadBag(const std::string& folder, bool hold) {
  RosbagOptions o;
  o.topics.lidar = "/points";
  const SensorLog log = ReadRosbag2(folder, o);
  std::vector<LidarScan> held;
  size_t points = 0;
  for (size_t i = 0; i < log.scans.size(); ++i) {
    LidarScan s = log.LoadScan(i);
    points += s.points.size();
    if (hold) held.push_back(std::move(s));
  }
  std::printf("%zu\n", points);
  return points == log.scans.size() * kPoints ? 0 : 1;
}

struct Run {
  double peak_mib = 0.0;
  double seconds = 0.0;
};

Run Measure(const std::string& self, const fs::path& folder, bool hold) {
  const auto t0 = std::chrono::steady_clock::now();
  const pid_t pid = fork();
  if (pid == 0) {
    const char* mode = hold ? "--read-hold" : "--read";
    const int devnull = ::open("/dev/null", O_WRONLY);
    if (devnull >= 0) dup2(devnull, STDOUT_FILENO);
    execl(self.c_str(), self.c_str(), mode, folder.c_str(), static_cast<char*>(nullptr));
    _exit(127);
  }
  int status = 0;
  rusage usage{};
  if (pid < 0 || wait4(pid, &status, 0, &usage) != pid || !WIFEXITED(status) ||
      WEXITSTATUS(status) != 0) {
    throw Error("rosbag2_stream_bench: the reading process failed on " + folder.string());
  }
  Run r;
  r.peak_mib = static_cast<double>(usage.ru_maxrss) / 1024.0;  // ru_maxrss is in KiB
  r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return r;
}

double FolderMiB(const fs::path& folder) {
  uintmax_t bytes = 0;
  for (const auto& e : fs::directory_iterator(folder)) bytes += fs::file_size(e.path());
  return static_cast<double>(bytes) / (1024.0 * 1024.0);
}

int Main(int argc, char** argv) {
  if (argc > 1 && (std::string(argv[1]) == "--help" || std::string(argv[1]) == "-h")) {
    std::printf("usage: rosbag2_stream_bench [DIR]  (writes, reads and removes two ROS 2 bags)\n");
    return 0;
  }
  if (argc == 3 && (std::string(argv[1]) == "--read" || std::string(argv[1]) == "--read-hold")) {
    return ReadBag(argv[2], std::string(argv[1]) == "--read-hold");
  }
  const fs::path dir = argc > 1 ? fs::path(argv[1])
                                : fs::temp_directory_path() /
                                      ("fusemap_rosbag2_stream_" + std::to_string(::getpid()));
  const std::string self = fs::read_symlink("/proc/self/exe").string();
  std::printf("ROS 2 bag, /points only, %d points per scan; every scan loaded once\n", kPoints);
  std::printf("%8s %10s %18s %18s %14s\n", "scans", "bag MiB", "peak RSS streamed", "peak RSS held",
              "streamed s");
  for (int scans : {100, 1000}) {
    const fs::path folder = dir / ("bag_" + std::to_string(scans));
    WriteBag(folder, scans);
    const Run streamed = Measure(self, folder, false);
    const Run held = Measure(self, folder, true);
    std::printf("%8d %10.1f %14.1f MiB %14.1f MiB %14.2f\n", scans, FolderMiB(folder),
                streamed.peak_mib, held.peak_mib, streamed.seconds);
    fs::remove_all(folder);
  }
  fs::remove_all(dir);
  return 0;
}

}  // namespace
}  // namespace fusemap

int main(int argc, char** argv) {
  try {
    return fusemap::Main(argc, argv);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "rosbag2_stream_bench: %s\n", e.what());
    return 1;
  }
}
