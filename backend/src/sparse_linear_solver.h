// The sparse Cholesky factorizations behind SparseLm (internal to the backend library): each
// factors the upper triangle of a symmetric matrix given in compressed-column form, in the
// natural order (SparseLm orders the blocks itself), and solves with the factor.
#pragma once

#include <memory>

#include "fusemap/backend/sparse_lm.h"

namespace fusemap::sparse_lm {

class LinearSolver {
 public:
  virtual ~LinearSolver() = default;
  virtual bool Analyze(int n, const int* colptr, const int* rows) = 0;
  /// False when the matrix is not positive definite.
  virtual bool Factorize(const double* values) = 0;
  virtual void Solve(const double* b, double* x) = 0;
  virtual long long FactorNonzeros() const = 0;
  /// Floating-point operations of one numeric factorization (0 when unknown).
  virtual double FactorFlops() const = 0;
};

/// A solver of the given kind; kByFill must have been resolved first (ResolveByFill), it is
/// taken as kEigenSimplicial here.
std::unique_ptr<LinearSolver> MakeLinearSolver(SparseFactorization f);

/// The kind kByFill stands for on this pattern: Eigen's simplicial LDL^T, or CHOLMOD supernodal
/// when there are at least `min_variables` variables and the factor needs at least
/// `supernodal_flops_per_nonzero` operations per nonzero (from CHOLMOD's simplicial analysis).
SparseFactorization ResolveByFill(int n, const int* colptr, const int* rows, int min_variables,
                                  double supernodal_flops_per_nonzero);

}  // namespace fusemap::sparse_lm
