// The round loop the per-run noise calibrations share (the covariance scales of
// KeyFrameGraph::CalibrateCovarianceScales and the GNSS noise split): each round estimates from
// the residuals of the last solve, applies what it found unless nothing moved by more than the
// round's tolerance, and solves again; the loop ends on a settled round, a round that cannot
// estimate, or after max_rounds.
#pragma once

#include <algorithm>
#include <cmath>

namespace fusemap {

/// Whether `after` differs from `before` by more than `tolerance` of |before|.
inline bool MovedBy(double before, double after, double tolerance) {
  return std::abs(after - before) > tolerance * std::max(std::abs(before), 1e-12);
}

enum class RoundOutcome {
  kApplied,  ///< new figures are in the graph: solve again and go on
  kSettled,  ///< no figure moved by more than the tolerance: nothing applied, stop
  kStopped,  ///< no estimate (too little data, invalid): nothing applied, stop
};

/// Runs `round(n)` for n = 0, 1, ... up to max_rounds, calling `solve()` after every applied
/// round. Returns the number of rounds run.
template <class Round, class Solve>
int RunCalibrationRounds(int max_rounds, Round&& round, Solve&& solve) {
  for (int n = 0; n < max_rounds; ++n) {
    if (round(n) != RoundOutcome::kApplied) return n + 1;
    solve();
  }
  return max_rounds;
}

}  // namespace fusemap
