// Simulator speed: lidar sweeps of the default city drive at 0.2 deg azimuth (64 beams, 115k
// rays each), one at a time (both cores inside the sweep) and many in parallel as the KITTI writer
// runs them; the figure to read is `s_per_1000_scans` (target: < 60 s on 2 cores).
#include <benchmark/benchmark.h>
#include <tbb/parallel_for.h>

#include <atomic>
#include <ctime>

#include "fusemap/sim/simulate.h"

namespace {

using fusemap::sim::SimConfig;
using fusemap::sim::SimResult;

const SimResult& Drive(double az_deg) {
  static SimResult r02 = [] {
    SimConfig c;
    c.lidar.azimuth_res_deg = 0.2;
    return fusemap::sim::SimulateDrive(c);
  }();
  static SimResult r04 = [] {
    SimConfig c;
    c.lidar.azimuth_res_deg = 0.4;
    return fusemap::sim::SimulateDrive(c);
  }();
  return az_deg < 0.3 ? r02 : r04;
}

void BM_SimulateDrive(benchmark::State& state) {
  for (auto _ : state) {
    SimResult r = fusemap::sim::SimulateDrive(SimConfig{});
    benchmark::DoNotOptimize(r.imu.data());
  }
}
BENCHMARK(BM_SimulateDrive)->Unit(benchmark::kMillisecond)->Iterations(3);

void BM_OneSweep(benchmark::State& state) {
  const SimResult& r = Drive(state.range(0) / 10.0);
  size_t k = 0, points = 0;
  const std::clock_t c0 = std::clock();  // CPU time of all threads (the machine may be shared)
  for (auto _ : state) {
    const auto s = r.Sweep(300 + (k++ % 500));
    points += s.scan.points.size();
  }
  const double cpu_s = static_cast<double>(std::clock() - c0) / CLOCKS_PER_SEC;
  state.counters["cpu_ms_per_scan"] = 1e3 * cpu_s / static_cast<double>(k);
  state.counters["s_per_1000_scans_2_idle_cores"] = cpu_s / static_cast<double>(k) * 1000.0 / 2.0;
  state.counters["points_per_scan"] = static_cast<double>(points) / static_cast<double>(k);
  state.counters["scans_per_s"] =
      benchmark::Counter(static_cast<double>(k), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_OneSweep)->Arg(2)->Arg(4)->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_ManySweepsParallel(benchmark::State& state) {
  const SimResult& r = Drive(state.range(0) / 10.0);
  constexpr size_t kScans = 100;
  const std::clock_t c0 = std::clock();
  for (auto _ : state) {
    std::atomic<size_t> points{0};
    tbb::parallel_for(size_t{0}, kScans,
                      [&](size_t i) { points += r.Sweep(200 + 7 * i).scan.points.size(); });
    benchmark::DoNotOptimize(points.load());
  }
  const double cpu_s = static_cast<double>(std::clock() - c0) / CLOCKS_PER_SEC;
  state.counters["s_per_1000_scans_2_idle_cores"] =
      cpu_s / (static_cast<double>(state.iterations()) * kScans) * 1000.0 / 2.0;
  state.counters["s_per_1000_scans"] =
      benchmark::Counter(static_cast<double>(state.iterations()) * kScans / 1000.0,
                         benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
}
BENCHMARK(BM_ManySweepsParallel)
    ->Arg(2)
    ->Arg(4)
    ->Unit(benchmark::kSecond)
    ->UseRealTime()
    ->Repetitions(3)
    ->ReportAggregatesOnly(true);

}  // namespace

BENCHMARK_MAIN();
