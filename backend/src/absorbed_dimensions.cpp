// The per-group hat-matrix traces with the held columns split off (absorbed_dimensions.h).
#include "fusemap/backend/absorbed_dimensions.h"

#include <Eigen/Dense>
#include <Eigen/SparseCholesky>
#include <algorithm>
#include <cmath>
#include <memory>
#include <random>

#include "fusemap/core/error.h"

namespace fusemap {
namespace {

using ColMajorSparse = Eigen::SparseMatrix<double>;

constexpr int kRefinements = 3;  // the first solve and two refinements

/// J's columns split into the free ones (J_f) and the held ones (J_h), each in J's order.
void SplitColumns(const RowMajorSparse& J, const std::vector<bool>& held, ColMajorSparse* Jf,
                  ColMajorSparse* Jh) {
  std::vector<int> index(static_cast<size_t>(J.cols()));
  int nf = 0, nh = 0;
  for (size_t c = 0; c < index.size(); ++c) index[c] = held[c] ? nh++ : nf++;
  std::vector<Eigen::Triplet<double>> tf, th;
  for (int r = 0; r < J.outerSize(); ++r) {
    for (RowMajorSparse::InnerIterator it(J, r); it; ++it) {
      const int c = static_cast<int>(it.col());
      (held[static_cast<size_t>(c)] ? th : tf)
          .emplace_back(r, index[static_cast<size_t>(c)], it.value());
    }
  }
  Jf->resize(J.rows(), nf);
  Jf->setFromTriplets(tf.begin(), tf.end());
  Jh->resize(J.rows(), nh);
  Jh->setFromTriplets(th.begin(), th.end());
}

/// Q, an orthonormal basis of the columns of M = (I - J_f H_ff^-1 J_f^T) J_h (P_M = Q Q^T).
Eigen::MatrixXd HeldBasis(const ColMajorSparse& Jf, const ColMajorSparse& Jh,
                          const Eigen::SimplicialLDLT<ColMajorSparse>* ldlt,
                          double rank_tolerance) {
  Eigen::MatrixXd M = Eigen::MatrixXd(Jh);
  if (ldlt != nullptr) {
    // M is the residual of the least-squares fit of J_h by J_f. The normal equations alone
    // leave in it an error of about the rounding times cond(H_ff) times |J_h|, which can be as
    // large as a loose prior's rows; each refinement step fits that error again and subtracts
    // it (corrected semi-normal equations), down to the rounding of |J_h| itself.
    Eigen::MatrixXd Y = Eigen::MatrixXd::Zero(Jf.cols(), Jh.cols());
    for (int step = 0; step < kRefinements; ++step) {
      Y += ldlt->solve(Eigen::MatrixXd(Jf.transpose() * M));
      M = Eigen::MatrixXd(Jh) - Jf * Y;
    }
  }
  Eigen::ColPivHouseholderQR<Eigen::MatrixXd> qr(M);
  qr.setThreshold(rank_tolerance);
  const Eigen::Index rank = qr.rank();
  return qr.householderQ() * Eigen::MatrixXd::Identity(M.rows(), rank);
}

/// H_ff = J_f^T J_f factored as it is, or, when a pivot is at or below `regularize` times the
/// largest diagonal entry (a direction the free columns do not observe), with that added to the
/// diagonal.
std::unique_ptr<Eigen::SimplicialLDLT<ColMajorSparse>> FactorFree(const ColMajorSparse& Jf,
                                                                  double regularize) {
  ColMajorSparse H = Jf.transpose() * Jf;
  double max_diag = 0.0;
  for (int n = 0; n < H.cols(); ++n) max_diag = std::max(max_diag, H.coeff(n, n));
  const double floor = regularize * std::max(max_diag, 1e-300);
  auto ldlt = std::make_unique<Eigen::SimplicialLDLT<ColMajorSparse>>(H);
  if (ldlt->info() == Eigen::Success && ldlt->vectorD().minCoeff() > floor) return ldlt;
  ColMajorSparse eye(H.rows(), H.cols());
  eye.setIdentity();
  H += floor * eye;
  ldlt->compute(H);
  if (ldlt->info() != Eigen::Success) {
    throw NumericError("AbsorbedDimensions: J^T J could not be factored");
  }
  return ldlt;
}

}  // namespace

// The free part, tr(J_g,f H_ff^-1 J_g,f^T), is the sum over the columns u of J_g,f^T E of
// u^T H_ff^-1 u, with E the identity (exact) or probe sign columns over their number
// (Hutchinson: E[z z^T] = I).
std::map<std::string, double> AbsorbedDimensions(
    const RowMajorSparse& J, const std::map<std::string, std::vector<int>>& rows_of,
    const std::vector<bool>& held, const AbsorbedOptions& options) {
  std::map<std::string, std::vector<RowCombination>> combinations_of;
  for (const auto& [name, rows] : rows_of) {
    std::vector<RowCombination>& c = combinations_of[name];
    c.reserve(rows.size());
    for (const int r : rows) c.push_back({{r, 1.0}});
  }
  return AbsorbedDimensions(J, combinations_of, held, options);
}

std::map<std::string, double> AbsorbedDimensions(
    const RowMajorSparse& J,
    const std::map<std::string, std::vector<RowCombination>>& combinations_of,
    const std::vector<bool>& held, const AbsorbedOptions& options) {
  if (static_cast<Eigen::Index>(held.size()) != J.cols()) {
    throw Error("AbsorbedDimensions: held has " + std::to_string(held.size()) + " entries for " +
                std::to_string(J.cols()) + " columns");
  }
  ColMajorSparse Jf, Jh;
  SplitColumns(J, held, &Jf, &Jh);
  std::unique_ptr<Eigen::SimplicialLDLT<ColMajorSparse>> ldlt;
  if (Jf.cols() > 0) ldlt = FactorFree(Jf, options.regularize);
  Eigen::MatrixXd held_basis = Eigen::MatrixXd::Zero(J.rows(), 0);
  if (Jh.cols() > 0) held_basis = HeldBasis(Jf, Jh, ldlt.get(), options.rank_tolerance);
  const Eigen::VectorXd held_leverage = held_basis.rowwise().squaredNorm();  // diag(P_M)
  const RowMajorSparse Jfr = Jf;
  std::map<std::string, double> absorbed;
  for (const auto& [name, combinations] : combinations_of) {
    double a = 0.0;
    for (const RowCombination& c : combinations) {
      if (c.size() == 1 && c[0].second == 1.0) {
        a += held_leverage(c[0].first);
        continue;
      }
      Eigen::RowVectorXd q = Eigen::RowVectorXd::Zero(held_basis.cols());
      for (const auto& [r, w] : c) q += w * held_basis.row(r);
      a += q.squaredNorm();
    }
    if (ldlt && !combinations.empty()) {
      const bool exact = static_cast<int>(combinations.size()) <= options.exact_rows;
      const int cols = exact ? static_cast<int>(combinations.size()) : options.probes;
      std::mt19937 rng(static_cast<std::mt19937::result_type>(combinations.size()));
      Eigen::MatrixXd U = Eigen::MatrixXd::Zero(Jf.cols(), cols);
      for (size_t n = 0; n < combinations.size(); ++n) {
        Eigen::RowVectorXd z = Eigen::RowVectorXd::Zero(cols);
        if (exact) {
          z(static_cast<Eigen::Index>(n)) = 1.0;
        } else {
          for (int k = 0; k < cols; ++k) z(k) = (rng() & 1u) ? 1.0 : -1.0;
        }
        for (const auto& [r, w] : combinations[n]) {
          for (RowMajorSparse::InnerIterator it(Jfr, r); it; ++it) {
            U.row(it.col()) += (w * it.value()) * z;
          }
        }
      }
      const Eigen::MatrixXd X = ldlt->solve(U);
      a += (U.cwiseProduct(X)).sum() / (exact ? 1.0 : options.probes);
    }
    if (!std::isfinite(a)) {
      throw NumericError("AbsorbedDimensions: the figure of the " + name + " rows is not finite");
    }
    absorbed[name] = a;
  }
  return absorbed;
}

}  // namespace fusemap
