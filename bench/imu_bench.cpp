// IMU pre-integration and factor costs: ns per IMU sample for propagation with covariance and bias
// Jacobians, and us per IMU-factor evaluation with all Jacobians.
#include <benchmark/benchmark.h>

#include "fusemap/core/so3.h"
#include "fusemap/factors/imu_factor.h"
#include "fusemap/factors/pose_manifold.h"
#include "fusemap/preintegration/imu_preintegration.h"
#include "fusemap/preintegration/imu_scenario.h"

namespace fusemap {
namespace {

using Eigen::Vector3d;

std::vector<ImuSample> Samples(int n) {
  ImuSimOptions opt;
  opt.rate_hz = 200.0;
  opt.add_noise = true;
  return SimulateImu(ImuScenario::Circle(10.0, 5.0), 0.0, (n - 1) / 200.0, opt);
}

void BM_PreintegratePerSample(benchmark::State& state) {
  const auto samples = Samples(static_cast<int>(state.range(0)));
  for (auto _ : state) {
    auto pre =
        ImuPreintegration::FromSamples(samples, ImuNoise{}, Vector3d::Zero(), Vector3d::Zero());
    benchmark::DoNotOptimize(pre.covariance().data());
  }
  // Steps integrated = samples - 1; report the time per sample.
  state.SetItemsProcessed(state.iterations() * (static_cast<int64_t>(samples.size()) - 1));
  // kIsRate | kInvert turns the count into seconds per sample; shown in the counter column.
  state.counters["s_per_sample"] = benchmark::Counter(
      static_cast<double>(state.iterations()) * static_cast<double>(samples.size() - 1),
      benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
}
BENCHMARK(BM_PreintegratePerSample)->Arg(20)->Arg(200)->Arg(2000);

void BM_ImuFactorEvaluateWithJacobians(benchmark::State& state) {
  const auto samples = Samples(21);
  ImuFactor f(std::make_shared<ImuPreintegration>(
      ImuPreintegration::FromSamples(samples, ImuNoise{}, Vector3d::Zero(), Vector3d::Zero())));
  double pose_i[7], sb_i[9] = {5, 0, 0, 0.01, 0, 0, 0, 0.001, 0}, pose_j[7], sb_j[9] = {5, 0.5, 0};
  PoseToArray(SE3(so3::ExpQ(Vector3d(0.1, 0.2, 0.3)), Vector3d(1, 2, 3)), pose_i);
  PoseToArray(SE3(so3::ExpQ(Vector3d(0.1, 0.25, 0.35)), Vector3d(1.5, 2.1, 3)), pose_j);
  const double* params[4] = {pose_i, sb_i, pose_j, sb_j};
  double r[15], J0[105], J1[135], J2[105], J3[135];
  double* jac[4] = {J0, J1, J2, J3};
  for (auto _ : state) {
    f.Evaluate(params, r, jac);
    benchmark::DoNotOptimize(r);
    benchmark::DoNotOptimize(J3);
  }
}
BENCHMARK(BM_ImuFactorEvaluateWithJacobians);

}  // namespace
}  // namespace fusemap

BENCHMARK_MAIN();
