#include "fusemap/preintegration/imu_check.h"

#include <Eigen/Cholesky>
#include <algorithm>
#include <cmath>
#include <sstream>

#include "fusemap/core/conventions.h"
#include "fusemap/core/error.h"
#include "fusemap/preintegration/imu_preintegration.h"
#include "fusemap/preintegration/imu_samples.h"

namespace fusemap {
namespace {

double Quantile(const std::vector<double>& sorted, double q) {
  const double pos = q * static_cast<double>(sorted.size() - 1);
  const size_t lo = static_cast<size_t>(std::floor(pos));
  const size_t hi = std::min(lo + 1, sorted.size() - 1);
  const double f = pos - static_cast<double>(lo);
  return sorted[lo] + f * (sorted[hi] - sorted[lo]);
}

}  // namespace

Percentiles ComputePercentiles(std::vector<double> values) {
  Percentiles out;
  if (values.empty()) return out;
  std::sort(values.begin(), values.end());
  out.median = Quantile(values, 0.5);
  out.p95 = Quantile(values, 0.95);
  out.max = values.back();
  return out;
}

ImuCheckResult RunImuCheck(const std::vector<ImuSample>& imu, const std::vector<NavState>& gt,
                           const ImuCheckOptions& options) {
  if (!(options.window_s > 0.0) || !std::isfinite(options.window_s)) {
    std::ostringstream os;
    os << "must be a positive number of seconds, got " << options.window_s;
    throw ConfigError("window", os.str());
  }
  options.noise.Validate("noise");
  if (imu.size() < 2 || gt.size() < 2)
    throw Error("IMU check needs at least 2 IMU samples and 2 ground-truth states");

  const int64_t window_ns = SecToNs(options.window_s);
  // Ground-truth stamps rarely fall exactly a window apart: accept the first state at least a
  // window minus 1 ms after the start.
  const int64_t slack_ns = 1'000'000;
  ImuCheckResult result;
  size_t i = 0;
  while (i < gt.size() && gt[i].t_ns < imu.front().t_ns) ++i;
  while (i < gt.size()) {
    size_t j = i + 1;
    while (j < gt.size() && gt[j].t_ns - gt[i].t_ns < window_ns - slack_ns) ++j;
    if (j >= gt.size() || gt[j].t_ns > imu.back().t_ns) break;
    const auto samples = SliceImu(imu, gt[i].t_ns, gt[j].t_ns);
    const auto pre = ImuPreintegration::FromSamples(samples, options.noise, gt[i].ba, gt[i].bg);
    const Vector15d r = pre.Residual(gt[i], gt[j]);
    const Eigen::Matrix<double, 9, 9> P = pre.covariance().topLeftCorner<9, 9>();
    const Eigen::Matrix<double, 9, 1> e = r.head<9>();
    ImuCheckWindow w;
    w.t_i_ns = gt[i].t_ns;
    w.t_j_ns = gt[j].t_ns;
    w.err_p = r.segment<3>(es::kP).norm();
    w.err_theta_deg = r.segment<3>(es::kTheta).norm() * 180.0 / M_PI;
    w.err_v = r.segment<3>(es::kV).norm();
    w.nees = e.dot(P.ldlt().solve(e));
    result.windows.push_back(w);
    i = j;
  }
  if (result.windows.empty()) {
    std::ostringstream os;
    os << "no " << options.window_s << " s window of ground truth lies inside the IMU data ("
       << NsToSec(imu.front().t_ns) << " to " << NsToSec(imu.back().t_ns) << " s)";
    throw Error(os.str());
  }
  std::vector<double> ep, et, ev;
  double nees = 0.0;
  for (const auto& w : result.windows) {
    ep.push_back(w.err_p);
    et.push_back(w.err_theta_deg);
    ev.push_back(w.err_v);
    nees += w.nees;
  }
  result.p = ComputePercentiles(ep);
  result.theta_deg = ComputePercentiles(et);
  result.v = ComputePercentiles(ev);
  result.mean_nees = nees / static_cast<double>(result.windows.size());
  if (!std::isfinite(result.mean_nees)) {
    // Overflowing samples or densities: a figure of NaN or infinity is no result.
    throw NumericError("IMU check: the NEES is not finite (" + std::to_string(result.mean_nees) +
                       "); the samples or the noise densities overflow the covariance");
  }
  result.suggested_noise_scale = std::sqrt(result.mean_nees / 9.0);
  return result;
}

}  // namespace fusemap
