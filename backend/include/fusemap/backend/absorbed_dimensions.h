// What the estimated parameters absorb of each group of rows of a whitened Jacobian J (m x n):
// a_g = tr(J_g H^-1 J_g^T), H = J^T J, the trace of the hat matrix J H^-1 J^T over the group's
// rows. The redundancy of the group is its row count minus a_g (docs/math.md, "Redundancy").
//
// A graph whose only hold on the gauge (the frame of the whole trajectory) is a loose prior has
// an H that is nearly singular in those directions, and a plain factorization of it gives a_g
// to the rounding of that near-singularity. Here the columns `held` (the blocks the priors
// touch) are split off first: with J = [J_f J_h],
//   J H^-1 J^T = J_f H_ff^-1 J_f^T + P_M,  M = (I - J_f H_ff^-1 J_f^T) J_h,
// P_M the orthogonal projector onto the columns of M (a rank-revealing QR of M). H_ff holds the
// gauge through the factors that tie the other blocks to the held ones, so it is well
// conditioned, and P_M does not depend on how large the prior's weight is. The identity is exact
// for any split; only its rounding differs.
#pragma once

#include <Eigen/SparseCore>
#include <map>
#include <string>
#include <vector>

namespace fusemap {

using RowMajorSparse = Eigen::SparseMatrix<double, Eigen::RowMajor, int>;

struct AbsorbedOptions {
  /// Groups of at most this many rows get the exact trace of their part of J_f H_ff^-1 J_f^T,
  /// larger ones a Hutchinson estimate with `probes` seeded sign vectors. The P_M part is
  /// always exact (M has as many columns as are held).
  int exact_rows = 96;
  int probes = 32;
  /// When a pivot of H_ff's LDL^T is at or below this times H_ff's largest diagonal entry (the
  /// free columns alone are rank deficient: no prior, or a direction no factor observes), this
  /// times that entry is added to the diagonal; otherwise H_ff is factored as it is.
  double regularize = 1e-10;
  /// A pivot of the column-pivoted QR of M at or below this times the largest pivot counts as
  /// zero (a held direction no row observes).
  double rank_tolerance = 1e-12;
};

/// a_g for each group of rows (rows_of: group -> its row indices of J); held[c] marks the
/// columns split off (held.size() == J.cols(); all false gives the plain H^-1 with the
/// regularization). Throws NumericError when H_ff cannot be factored or a figure is not finite.
std::map<std::string, double> AbsorbedDimensions(
    const RowMajorSparse& J, const std::map<std::string, std::vector<int>>& rows_of,
    const std::vector<bool>& held, const AbsorbedOptions& options = {});

/// A combination sum_i c_i J_{r_i} of J's rows, as (r_i, c_i).
using RowCombination = std::vector<std::pair<int, double>>;

/// The same for groups of row combinations: a_g = sum over the group's combinations c of
/// c^T J H^-1 J^T c. With the columns of B as combinations of one factor's rows this is
/// tr(B^T A B), A that factor's block of the hat matrix: for B B^T = W, the part of the factor's
/// dimension a weight W over its rows gives to the parameters (a noise source's part of a
/// whitened covariance, wheel_noise_split.h). A group of single rows with coefficient 1 is a
/// group of the overload above, with the same figure.
std::map<std::string, double> AbsorbedDimensions(
    const RowMajorSparse& J,
    const std::map<std::string, std::vector<RowCombination>>& combinations_of,
    const std::vector<bool>& held, const AbsorbedOptions& options = {});

}  // namespace fusemap
