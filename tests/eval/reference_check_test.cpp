// The reference check: positions against integrated velocities, and the RTS smoother that makes
// them agree. Synthetic motion with known truth first, then a copy of real OXTS packets with a
// position drift injected.
#include "fusemap/eval/reference_check.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>
#include <string>

#include "fusemap/core/error.h"
#include "fusemap/io/kitti_oxts.h"
#include "oxts_reference_util.h"

namespace fusemap::eval {
namespace {

namespace fs = std::filesystem;

// A car on a 200 m circle at 10 m/s for 120 s, 10 Hz, with positions and velocities measured with
// the stated noise.
struct Drive {
  std::vector<ReferenceState> measured;
  std::vector<Eigen::Vector3d> truth;
};

Drive CircleDrive(double sigma_p, double sigma_v, uint32_t seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> n(0.0, 1.0);
  Drive d;
  const double r = 200.0, w = 10.0 / r;
  for (int k = 0; k <= 1200; ++k) {
    const double t = 0.1 * k;
    const Eigen::Vector3d p(r * std::cos(w * t), r * std::sin(w * t), 0.01 * t);
    const Eigen::Vector3d v(-r * w * std::sin(w * t), r * w * std::cos(w * t), 0.01);
    ReferenceState s;
    s.t_ns = static_cast<int64_t>(k) * 100000000;
    s.p_w = p + sigma_p * Eigen::Vector3d(n(rng), n(rng), 2.0 * n(rng));
    s.v_w = v + sigma_v * Eigen::Vector3d(n(rng), n(rng), n(rng));
    s.sigma_p_h_m = sigma_p;
    s.sigma_p_v_m = 2.0 * sigma_p;
    s.sigma_v_mps = sigma_v;
    d.measured.push_back(s);
    d.truth.push_back(p);
  }
  return d;
}

// A bump of `peak` metres north that rises over `ramp` samples from sample `start` and falls back.
void InjectNorthBump(std::vector<ReferenceState>* s, size_t start, size_t ramp, double peak) {
  for (size_t k = start; k < start + 2 * ramp && k < s->size(); ++k) {
    const double u = static_cast<double>(k - start) / static_cast<double>(ramp);
    (*s)[k].p_w.y() += peak * (u <= 1.0 ? u : 2.0 - u);
  }
}

double RmsError(const std::vector<Eigen::Vector3d>& a, const std::vector<Eigen::Vector3d>& b) {
  double sum = 0.0;
  for (size_t i = 0; i < a.size(); ++i) sum += (a[i] - b[i]).head<2>().squaredNorm();
  return std::sqrt(sum / static_cast<double>(a.size()));
}

std::vector<Eigen::Vector3d> Positions(const std::vector<ReferenceState>& s) {
  std::vector<Eigen::Vector3d> p;
  for (const ReferenceState& x : s) p.push_back(x.p_w);
  return p;
}

TEST(ReferenceCheck, ConsistentReferencePasses) {
  const Drive d = CircleDrive(0.05, 0.01, 7);
  const ReferenceCheck c = CheckReference(d.measured);
  EXPECT_GT(c.windows, 100u);
  EXPECT_TRUE(c.consistent()) << "worst " << c.worst.horizontal_m << " m of " << c.worst.allowed_h_m
                              << " allowed";
  EXPECT_LT(c.max_horizontal_m, 0.5);
}

TEST(ReferenceCheck, PositionDriftIsFlaggedAndSmoothedAway) {
  Drive d = CircleDrive(0.05, 0.01, 8);
  // 3 m north over 15 s and back: the kind of slow error a GNSS/INS position can carry.
  InjectNorthBump(&d.measured, 300, 150, 3.0);
  const ReferenceCheck c = CheckReference(d.measured);
  EXPECT_FALSE(c.consistent());
  EXPECT_GT(c.max_horizontal_m, 2.0);
  EXPECT_GE(c.worst.t_end_ns, 300 * 100000000LL);
  EXPECT_LE(c.worst.t_start_ns, 600 * 100000000LL);

  const std::vector<Eigen::Vector3d> smoothed = SmoothReference(d.measured);
  const double raw = RmsError(Positions(d.measured), d.truth);
  const double fixed = RmsError(smoothed, d.truth);
  // Most of the drift is gone: the smoothed positions' error is below a third of the raw one.
  EXPECT_LT(fixed, raw / 3.0) << "raw " << raw << " m, smoothed " << fixed << " m";
}

TEST(ReferenceCheck, SmoothingAConsistentReferenceKeepsIt) {
  const Drive d = CircleDrive(0.05, 0.01, 9);
  const std::vector<Eigen::Vector3d> smoothed = SmoothReference(d.measured);
  // The smoother averages the position noise down: better than the raw positions, never worse.
  EXPECT_LT(RmsError(smoothed, d.truth), RmsError(Positions(d.measured), d.truth));
}

TEST(ReferenceCheck, BadInputIsRefused) {
  std::vector<ReferenceState> s(3);
  for (int i = 0; i < 3; ++i) s[i].t_ns = i;
  s[2].t_ns = 1;
  EXPECT_THROW(CheckReference(s), InputError);
  s[2].t_ns = 2;
  s[1].v_w.x() = std::nan("");
  EXPECT_THROW(CheckReference(s), InputError);
  EXPECT_THROW(SmoothReference(std::vector<ReferenceState>(1)), InputError);
  ReferenceCheckOptions o;
  o.window_s = 0.0;
  s[1].v_w.x() = 0.0;
  EXPECT_THROW(CheckReference(s, o), ConfigError);
}

// Real OXTS packets (the slides' drive), copied with a position drift injected into their
// latitude: the check flags the copy, not the original, and the smoothed copy is close to the
// original again.
TEST(ReferenceCheck, CorruptedOxtsCopyIsFlagged) {
  const fs::path src =
      fs::path(FUSEMAP_DATA_DIR) / "kitti/2011_10_03/2011_10_03_drive_0027_sync/oxts";
  if (!fs::exists(src / "timestamps.txt")) GTEST_SKIP() << "no KITTI 0027 OXTS at " << src;
  const fs::path dst = fs::temp_directory_path() / "fusemap_reference_check_oxts";
  fs::remove_all(dst);
  fs::create_directories(dst / "data");
  const int packets = 900;  // 90 s
  {
    std::ifstream in(src / "timestamps.txt");
    std::ofstream out(dst / "timestamps.txt");
    std::string line;
    for (int i = 0; i < packets && std::getline(in, line); ++i) out << line << "\n";
  }
  const double deg_per_m = 1.0 / 111320.0;  // of latitude
  for (int i = 0; i < packets; ++i) {
    char name[32];
    std::snprintf(name, sizeof(name), "%010d.txt", i);
    std::ifstream in(src / "data" / name);
    std::vector<std::string> f;
    std::string tok;
    while (in >> tok) f.push_back(tok);
    ASSERT_EQ(f.size(), 30u) << name;
    // 3 m north over 15 s from packet 300, and back over the next 15 s.
    const double u = (i - 300) / 150.0;
    const double bump = i < 300 || i >= 600 ? 0.0 : 3.0 * (u <= 1.0 ? u : 2.0 - u);
    std::ostringstream lat;
    lat.precision(12);
    lat << std::stod(f[0]) + bump * deg_per_m;
    f[0] = lat.str();
    std::ofstream out(dst / "data" / name);
    for (size_t k = 0; k < f.size(); ++k) out << (k ? " " : "") << f[k];
    out << "\n";
  }
  const std::vector<ReferenceState> original = ReferenceFromOxts(ReadOxts(src.string()));
  const std::vector<ReferenceState> corrupted = ReferenceFromOxts(ReadOxts(dst.string()));
  const std::vector<ReferenceState> head(original.begin(), original.begin() + packets);
  const ReferenceCheck c0 = CheckReference(head);
  const ReferenceCheck c1 = CheckReference(corrupted);
  // The original itself disagrees with its velocities beyond its stated accuracy (about 1.2 m
  // in 10 s against under 1 m allowed); the copy's worst window is worse by the bump.
  const auto ratio = [](const ReferenceCheck& c) {
    return std::max(c.worst.horizontal_m / c.worst.allowed_h_m,
                    c.worst.vertical_m / c.worst.allowed_v_m);
  };
  EXPECT_FALSE(c1.consistent());
  EXPECT_GT(ratio(c1), ratio(c0)) << ratio(c0) << " " << ratio(c1);
  EXPECT_GT(c1.windows_beyond, c0.windows_beyond + 5)
      << c0.windows_beyond << " " << c1.windows_beyond << " of " << c1.windows;
  // The worst window of the copy lies on the bump (packets 300-600 from the start).
  const int64_t t0 = head.front().t_ns;
  EXPECT_GT(c1.worst.t_end_ns - t0, 30LL * 1000000000);
  EXPECT_LT(c1.worst.t_start_ns - t0, 60LL * 1000000000);

  // The original's own positions are not the truth either, so the bump's trace is measured
  // between the smoothed copy and the smoothed original. The OXTS states 0.1 m for positions that
  // are off by 3 m, so the smoother cannot take all of the bump for a position error: it keeps
  // under 70 % of it (about 60 % measured), where the synthetic drive above keeps under a third.
  const std::vector<Eigen::Vector3d> smoothed = SmoothReference(corrupted);
  const double raw = RmsError(Positions(corrupted), Positions(head));
  const double fixed = RmsError(smoothed, SmoothReference(head));
  EXPECT_LT(fixed, 0.7 * raw) << "raw " << raw << " m, smoothed " << fixed << " m";
  fs::remove_all(dst);
}

}  // namespace
}  // namespace fusemap::eval
