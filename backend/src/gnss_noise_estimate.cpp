#include "fusemap/backend/gnss_noise_estimate.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <nlohmann/json.hpp>

namespace fusemap {
namespace {

constexpr int kTauSteps = 160;  // log-spaced grid of tau from a quarter bin to the longest lag

struct Bin {
  double sum = 0.0;     // of z_i . z_j
  double dt_sum = 0.0;  // of t_j - t_i
  int pairs = 0;
  double C() const { return sum / (3.0 * pairs); }
  double dt() const { return dt_sum / pairs; }
};

double MedianGap(const std::vector<GnssResidualSample>& s) {
  std::vector<double> gaps;
  for (size_t i = 1; i < s.size(); ++i) gaps.push_back(s[i].t_s - s[i - 1].t_s);
  std::nth_element(gaps.begin(), gaps.begin() + gaps.size() / 2, gaps.end());
  return gaps[gaps.size() / 2];
}

std::vector<Bin> Autocovariance(const std::vector<GnssResidualSample>& s, double width,
                                double max_lag) {
  std::vector<Bin> bins(static_cast<size_t>(std::floor(max_lag / width)) + 1);
  for (size_t i = 0; i < s.size(); ++i) {
    for (size_t j = i + 1; j < s.size(); ++j) {
      const double dt = s[j].t_s - s[i].t_s;
      const long b = std::lround(dt / width);
      if (b >= static_cast<long>(bins.size())) break;
      if (b < 1) continue;  // a pair closer than half a bin is not a lag
      Bin& bin = bins[static_cast<size_t>(b)];
      bin.sum += s[i].z.dot(s[j].z);
      bin.dt_sum += dt;
      ++bin.pairs;
    }
  }
  return bins;
}

// The amplitude and tau of C(dt) ~ a exp(-dt / tau) with the least weighted squared misfit.
void FitExponential(const std::vector<Bin>& bins, double tau_lo, double tau_hi, double* a_best,
                    double* tau_best) {
  double best = std::numeric_limits<double>::infinity();
  for (int n = 0; n < kTauSteps; ++n) {
    const double tau = tau_lo * std::pow(tau_hi / tau_lo, n / (kTauSteps - 1.0));
    double gc = 0.0, gg = 0.0;
    for (const Bin& b : bins) {
      if (b.pairs == 0) continue;
      const double g = std::exp(-b.dt() / tau);
      gc += b.pairs * g * b.C();
      gg += b.pairs * g * g;
    }
    const double a = gg > 0.0 ? std::max(0.0, gc / gg) : 0.0;
    double sse = 0.0;
    for (const Bin& b : bins) {
      if (b.pairs == 0) continue;
      const double d = b.C() - a * std::exp(-b.dt() / tau);
      sse += b.pairs * d * d;
    }
    if (sse < best) {
      best = sse;
      *a_best = a;
      *tau_best = tau;
    }
  }
}

// Gross errors (a fix far off, which the robust loss cuts) would size the white noise: a fix
// whose |z|^2 is above chi^2(3)'s 99.9 % quantile, times the median |z|^2 over chi^2(3)'s
// median, is left out.
std::vector<GnssResidualSample> WithoutGrossErrors(const std::vector<GnssResidualSample>& all,
                                                   int* outliers) {
  constexpr double kChi2Median3 = 2.366, kChi2Quantile999_3 = 16.27;
  std::vector<double> sq;
  for (const GnssResidualSample& s : all) sq.push_back(s.z.squaredNorm());
  std::nth_element(sq.begin(), sq.begin() + sq.size() / 2, sq.end());
  const double gate = kChi2Quantile999_3 * sq[sq.size() / 2] / kChi2Median3;
  std::vector<GnssResidualSample> kept;
  for (const GnssResidualSample& s : all) {
    if (s.z.squaredNorm() <= gate) kept.push_back(s);
  }
  *outliers = static_cast<int>(all.size() - kept.size());
  return kept;
}

}  // namespace

GnssNoiseEstimate EstimateGnssNoise(const std::vector<GnssResidualSample>& all,
                                    const GnssNoiseEstimateOptions& options) {
  GnssNoiseEstimate e;
  if (all.empty()) {
    e.reason = "no fixes";
    return e;
  }
  const std::vector<GnssResidualSample> samples = WithoutGrossErrors(all, &e.outliers);
  e.fixes = static_cast<int>(samples.size());
  if (e.fixes < std::max(3, options.min_fixes)) {
    e.reason = std::to_string(e.fixes) + " fixes, fewer than " + std::to_string(options.min_fixes);
    return e;
  }
  e.span_s = samples.back().t_s - samples.front().t_s;
  if (e.span_s < options.min_span_s) {
    e.reason = "the fixes span " + std::to_string(e.span_s) + " s, less than " +
               std::to_string(options.min_span_s) + " s";
    return e;
  }
  double c0 = 0.0;
  for (const GnssResidualSample& s : samples) c0 += s.z.squaredNorm();
  e.total_scale = c0 / (3.0 * e.fixes);
  const double width = MedianGap(samples);
  if (!(width > 0.0) || !(e.span_s > 0.0) || !std::isfinite(e.total_scale) ||
      !(e.total_scale > 0.0)) {
    e.reason = "degenerate residuals or stamps";
    return e;
  }
  // Lags up to a quarter of the run: beyond that few independent pairs remain per bin.
  const double max_lag = 0.25 * e.span_s;
  const std::vector<Bin> bins = Autocovariance(samples, width, max_lag);
  double a = 0.0, tau = 0.0;
  FitExponential(bins, 0.25 * width, std::max(max_lag, 0.25 * width), &a, &tau);
  const double f = std::clamp(a / e.total_scale, options.min_fraction, options.max_fraction);
  e.correlated_scale = f * e.total_scale;
  e.white_scale = (1.0 - f) * e.total_scale;
  e.tau_s = tau;
  e.valid = true;
  return e;
}

nlohmann::json ToJson(const GnssNoiseEstimate& e) {
  nlohmann::json j = {{"valid", e.valid},
                      {"fixes", e.fixes},
                      {"outliers_left_out", e.outliers},
                      {"span_s", e.span_s},
                      {"total_scale", e.total_scale},
                      {"white_scale", e.white_scale},
                      {"correlated_scale", e.correlated_scale},
                      {"correlated_fraction", e.fraction()},
                      {"correlation_time_s", e.tau_s}};
  if (!e.reason.empty()) j["reason"] = e.reason;
  return j;
}

}  // namespace fusemap
