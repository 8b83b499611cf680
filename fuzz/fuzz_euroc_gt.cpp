// EuRoC ground-truth CSV (io/src/euroc_csv.cpp): ReadEurocGroundTruth on a file of the bytes.
#include "fusemap/io/euroc_csv.h"
#include "fuzz_support.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace fusemap;
  const std::string path = fuzz::TempInput(data, size, "groundtruth.csv");
  std::vector<NavState> states;
  if (!fuzz::TypedErrorOrResult([&] { states = ReadEurocGroundTruth(path); })) return 0;
  fuzz::Require(!states.empty(), "accepted ground truth without states");
  for (size_t i = 0; i < states.size(); ++i) {
    const NavState& s = states[i];
    fuzz::RequireFinite(s.p, "position");
    fuzz::RequireFinite(s.q.coeffs(), "attitude");
    fuzz::Require(std::abs(s.q.norm() - 1.0) < 1e-6, "attitude is not a unit quaternion");
    fuzz::RequireFinite(s.v, "velocity");
    fuzz::RequireFinite(s.bg, "gyro bias");
    fuzz::RequireFinite(s.ba, "accelerometer bias");
    fuzz::Require(i == 0 || s.t_ns > states[i - 1].t_ns, "stamps do not increase");
  }
  return 0;
}
