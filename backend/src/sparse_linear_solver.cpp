#include "sparse_linear_solver.h"

#include <suitesparse/cholmod.h>

#include <Eigen/Core>
#include <Eigen/SparseCholesky>
#include <Eigen/SparseCore>
#include <algorithm>

#include "fusemap/core/error.h"

namespace fusemap::sparse_lm {
namespace {

class CholmodSolver final : public LinearSolver {
 public:
  explicit CholmodSolver(int supernodal) {
    cholmod_start(&common_);
    common_.nmethods = 1;
    common_.method[0].ordering = CHOLMOD_NATURAL;  // the blocks come ordered
    common_.postorder = 1;
    common_.supernodal = supernodal;
    common_.quick_return_if_not_posdef = 1;
    common_.print = 0;
    common_.error_handler = nullptr;
  }
  ~CholmodSolver() override {
    if (factor_) cholmod_free_factor(&factor_, &common_);
    cholmod_finish(&common_);
  }
  bool Analyze(int n, const int* colptr, const int* rows) override {
    matrix_ = cholmod_sparse{};
    matrix_.nrow = matrix_.ncol = static_cast<size_t>(n);
    matrix_.nzmax = static_cast<size_t>(colptr[n]);
    matrix_.p = const_cast<int*>(colptr);
    matrix_.i = const_cast<int*>(rows);
    matrix_.stype = 1;  // upper triangle
    matrix_.itype = CHOLMOD_INT;
    matrix_.xtype = CHOLMOD_PATTERN;
    matrix_.dtype = CHOLMOD_DOUBLE;
    matrix_.sorted = 1;
    matrix_.packed = 1;
    factor_ = cholmod_analyze(&matrix_, &common_);
    n_ = n;
    return factor_ != nullptr && common_.status == CHOLMOD_OK;
  }
  bool Factorize(const double* values) override {
    matrix_.x = const_cast<double*>(values);
    matrix_.xtype = CHOLMOD_REAL;
    const int ok = cholmod_factorize(&matrix_, factor_, &common_);
    return ok && common_.status == CHOLMOD_OK && factor_->minor == static_cast<size_t>(n_);
  }
  void Solve(const double* b, double* x) override {
    cholmod_dense B{};
    B.nrow = B.d = B.nzmax = static_cast<size_t>(n_);
    B.ncol = 1;
    B.x = const_cast<double*>(b);
    B.xtype = CHOLMOD_REAL;
    B.dtype = CHOLMOD_DOUBLE;
    cholmod_dense* X = cholmod_solve(CHOLMOD_A, factor_, &B, &common_);
    if (X == nullptr) throw NumericError("CHOLMOD back-substitution failed");
    std::copy_n(static_cast<const double*>(X->x), n_, x);
    cholmod_free_dense(&X, &common_);
  }
  long long FactorNonzeros() const override { return static_cast<long long>(common_.lnz); }
  /// Floating-point operations of the numeric factorization per nonzero of the factor, from the
  /// last analysis.
  double FlopsPerNonzero() const { return common_.lnz > 0 ? common_.fl / common_.lnz : 0.0; }
  double FactorFlops() const override { return common_.fl; }

 private:
  cholmod_common common_{};
  cholmod_sparse matrix_{};
  cholmod_factor* factor_ = nullptr;
  int n_ = 0;
};

class EigenSolver final : public LinearSolver {
 public:
  bool Analyze(int n, const int* colptr, const int* rows) override {
    a_.resize(n, n);
    a_.resizeNonZeros(colptr[n]);
    std::copy_n(colptr, n + 1, a_.outerIndexPtr());
    std::copy_n(rows, colptr[n], a_.innerIndexPtr());
    std::fill_n(a_.valuePtr(), colptr[n], 0.0);
    ldlt_.analyzePattern(a_);
    return ldlt_.info() == Eigen::Success;
  }
  bool Factorize(const double* values) override {
    std::copy_n(values, a_.nonZeros(), a_.valuePtr());
    ldlt_.factorize(a_);
    return ldlt_.info() == Eigen::Success && ldlt_.vectorD().minCoeff() > 0.0;
  }
  void Solve(const double* b, double* x) override {
    Eigen::Map<Eigen::VectorXd>(x, a_.rows()) =
        ldlt_.solve(Eigen::Map<const Eigen::VectorXd>(b, a_.rows()));
  }
  long long FactorNonzeros() const override {
    return ldlt_.matrixL().nestedExpression().nonZeros();
  }
  double FactorFlops() const override { return 0.0; }

 private:
  Eigen::SparseMatrix<double, Eigen::ColMajor, int> a_;
  Eigen::SimplicialLDLT<Eigen::SparseMatrix<double, Eigen::ColMajor, int>, Eigen::Upper,
                        Eigen::NaturalOrdering<int>>
      ldlt_;
};

}  // namespace

std::unique_ptr<LinearSolver> MakeLinearSolver(SparseFactorization f) {
  switch (f) {
    case SparseFactorization::kCholmodAuto:
      return std::make_unique<CholmodSolver>(CHOLMOD_AUTO);
    case SparseFactorization::kCholmodSupernodal:
      return std::make_unique<CholmodSolver>(CHOLMOD_SUPERNODAL);
    case SparseFactorization::kCholmodSimplicial:
      return std::make_unique<CholmodSolver>(CHOLMOD_SIMPLICIAL);
    case SparseFactorization::kEigenSimplicial:
    case SparseFactorization::kByFill:  // resolved by the caller
      return std::make_unique<EigenSolver>();
  }
  return std::make_unique<EigenSolver>();
}

SparseFactorization ResolveByFill(int n, const int* colptr, const int* rows, int min_variables,
                                  double supernodal_flops_per_nonzero) {
  if (n < min_variables) return SparseFactorization::kEigenSimplicial;
  // The simplicial analysis is cheap and counts the factor's nonzeros and flops.
  CholmodSolver probe(CHOLMOD_SIMPLICIAL);
  if (probe.Analyze(n, colptr, rows) && probe.FlopsPerNonzero() >= supernodal_flops_per_nonzero) {
    return SparseFactorization::kCholmodSupernodal;
  }
  return SparseFactorization::kEigenSimplicial;
}

}  // namespace fusemap::sparse_lm
