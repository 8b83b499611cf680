#include "fusemap/backend/sparse_lm.h"

#include <suitesparse/amd.h>
#include <suitesparse/cholmod.h>

#include <Eigen/Core>
#include <Eigen/SparseCholesky>
#include <Eigen/SparseCore>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <thread>

#include "fusemap/core/error.h"

namespace fusemap {
namespace {

using Clock = std::chrono::steady_clock;
double Since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

using RowMajor = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
using ColMajor = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic>;

// ---- factorizations of the upper triangle of a symmetric matrix in CSC form, natural order ----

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

// H[lo, hi] += Jl^T Jh for one pair of tangent blocks (row-major m x tl and m x th Jacobians).
// The columns of the hi block start at col_start[c] + offset; a diagonal block keeps rows <= c.
template <int TL, int TH>
void AddPairFixed(const double* jl, const double* jh, int m, bool diagonal, double* hv,
                  const int* col_start, int offset) {
  const Eigen::Map<const Eigen::Matrix<double, Eigen::Dynamic, TL, Eigen::RowMajor>> Jl(jl, m, TL);
  const Eigen::Map<const Eigen::Matrix<double, Eigen::Dynamic, TH, Eigen::RowMajor>> Jh(jh, m, TH);
  Eigen::Matrix<double, TL, TH> M;
  M.noalias() = Jl.transpose().lazyProduct(Jh);
  for (int c = 0; c < TH; ++c) {
    double* col = hv + col_start[c] + offset;
    const int rows_here = diagonal ? c + 1 : TL;
    for (int r = 0; r < rows_here; ++r) col[r] += M(r, c);
  }
}

void AddPair(const double* jl, const double* jh, int m, int tl, int th, bool diagonal, double* hv,
             const int* col_start, int offset, std::vector<double>& buffer) {
  if (tl == 6 && th == 6) return AddPairFixed<6, 6>(jl, jh, m, diagonal, hv, col_start, offset);
  if (tl == 6 && th == 9) return AddPairFixed<6, 9>(jl, jh, m, diagonal, hv, col_start, offset);
  if (tl == 9 && th == 6) return AddPairFixed<9, 6>(jl, jh, m, diagonal, hv, col_start, offset);
  if (tl == 9 && th == 9) return AddPairFixed<9, 9>(jl, jh, m, diagonal, hv, col_start, offset);
  buffer.resize(static_cast<size_t>(tl * th));
  Eigen::Map<ColMajor> M(buffer.data(), tl, th);
  M.noalias() = Eigen::Map<const RowMajor>(jl, m, tl).transpose().lazyProduct(
      Eigen::Map<const RowMajor>(jh, m, th));
  for (int c = 0; c < th; ++c) {
    double* col = hv + col_start[c] + offset;
    const int rows_here = diagonal ? c + 1 : tl;
    for (int r = 0; r < rows_here; ++r) col[r] += M(r, c);
  }
}

// J_tangent = J_ambient * PlusJacobian (row-major), with the pose manifold's 7 x 6 unrolled.
void TangentJacobian(const double* ja, const double* plus, int m, int size, int tangent,
                     double* jt) {
  if (size == 7 && tangent == 6) {
    Eigen::Map<Eigen::Matrix<double, Eigen::Dynamic, 6, Eigen::RowMajor>>(jt, m, 6).noalias() =
        Eigen::Map<const Eigen::Matrix<double, Eigen::Dynamic, 7, Eigen::RowMajor>>(ja, m, 7) *
        Eigen::Map<const Eigen::Matrix<double, 7, 6, Eigen::RowMajor>>(plus);
    return;
  }
  Eigen::Map<RowMajor>(jt, m, tangent).noalias() =
      Eigen::Map<const RowMajor>(ja, m, size)
          .lazyProduct(Eigen::Map<const RowMajor>(plus, size, tangent));
}

}  // namespace

struct SparseLm::Impl {
  struct Block {
    double* x;
    int size;
    int tangent;
    const ceres::Manifold* manifold;
    bool constant = false;
  };
  struct Residual {
    const ceres::CostFunction* cost;
    const ceres::LossFunction* loss;
    std::vector<int> blocks;
  };
  std::vector<Block> blocks;
  std::vector<Residual> residuals;

  // ---- per solve ----
  // A pair of variable slots of a residual and where their product goes in H.
  struct Pair {
    int lo, hi;  // slots; lo has the lower position in the ordering
    int col;     // first scalar column of the hi block
    int offset;  // row offset of the lo block (or of the diagonal block) within those columns
    bool diagonal;
  };
  struct Work {
    int index;  // into residuals
    int m;
    std::vector<const double*> at_x, at_candidate;
    std::vector<int> var;  // per slot: variable index or -1
    std::vector<Pair> pairs;
  };
  struct Scratch {
    std::vector<double> r, jac_ambient, jac_tangent;
    std::vector<double*> jac_ptrs, jt;
    std::vector<double> pair_buffer;
    std::vector<double> h, g;  // thread-private H values and gradient (threads > 0)
    double cost = 0.0;
    int failed = -1;
  };

  std::vector<Work> work;        // residuals on at least one variable block
  std::vector<Scratch> scratch;  // one per thread, kept across evaluations
  std::vector<int> fixed_residuals;
  std::vector<int> var_blocks;      // variable index -> block
  std::vector<int> var_tangent_at;  // variable index -> first scalar column
  std::vector<int> var_ambient_at;  // variable index -> offset in x / candidate
  std::vector<int> var_plus_at;     // variable index -> offset of its plus Jacobian (-1: none)
  std::vector<double> x, candidate, plus_jacobians;
  std::vector<int> colptr, rows, diagonal_at;
  std::vector<double> h, damped, g, delta, jacobi_scale2;
  int n = 0;

  void Setup();
  void PlusJacobians();
  double Linearize(int threads, int* failed);
  double CostAt(const std::vector<double>& values, int threads);
  void EvaluateRange(size_t begin, size_t end, bool at_x, bool jacobians, Scratch& s, double* hv,
                     double* gv);
  double QuadraticForm(const std::vector<double>& v) const;
  /// y = (H + diag(damping)) v
  void Multiply(const std::vector<double>& damping, const std::vector<double>& v,
                std::vector<double>& y) const;
  /// Solves (H + diag(damping)) x = b by conjugate gradients preconditioned with `factor`; returns
  /// the iterations, or -1 when |residual| <= tolerance |b| is not reached within max_iterations.
  int Pcg(LinearSolver& factor, const std::vector<double>& damping, const std::vector<double>& b,
          double tolerance, int max_iterations, std::vector<double>& out) const;
};

SparseLm::SparseLm() : impl_(std::make_unique<Impl>()) {}
SparseLm::~SparseLm() = default;

int SparseLm::AddParameterBlock(double* x, int size, const ceres::Manifold* manifold) {
  if (x == nullptr || size < 1)
    throw Error("SparseLm: parameter block needs values and a size >= 1");
  if (manifold && manifold->AmbientSize() != size) {
    throw Error("SparseLm: manifold ambient size " + std::to_string(manifold->AmbientSize()) +
                " differs from block size " + std::to_string(size));
  }
  impl_->blocks.push_back({x, size, manifold ? manifold->TangentSize() : size, manifold});
  return static_cast<int>(impl_->blocks.size()) - 1;
}

void SparseLm::SetParameterBlockConstant(int block) {
  if (block < 0 || block >= NumParameterBlocks())
    throw Error("SparseLm: no parameter block " + std::to_string(block));
  impl_->blocks[static_cast<size_t>(block)].constant = true;
}

int SparseLm::AddResidualBlock(const ceres::CostFunction* cost, const ceres::LossFunction* loss,
                               const std::vector<int>& blocks) {
  if (cost == nullptr) throw Error("SparseLm: null cost function");
  const std::vector<int32_t>& sizes = cost->parameter_block_sizes();
  if (sizes.size() != blocks.size()) {
    throw Error("SparseLm: cost function has " + std::to_string(sizes.size()) +
                " parameter blocks, got " + std::to_string(blocks.size()));
  }
  for (size_t k = 0; k < blocks.size(); ++k) {
    if (blocks[k] < 0 || blocks[k] >= NumParameterBlocks()) {
      throw Error("SparseLm: no parameter block " + std::to_string(blocks[k]));
    }
    if (impl_->blocks[static_cast<size_t>(blocks[k])].size != sizes[k]) {
      throw Error("SparseLm: parameter block " + std::to_string(k) + " has size " +
                  std::to_string(impl_->blocks[static_cast<size_t>(blocks[k])].size) +
                  ", the cost function expects " + std::to_string(sizes[k]));
    }
    for (size_t j = 0; j < k; ++j) {
      if (blocks[j] == blocks[k])
        throw Error("SparseLm: a residual block uses a parameter block twice");
    }
  }
  impl_->residuals.push_back({cost, loss, blocks});
  return static_cast<int>(impl_->residuals.size()) - 1;
}

int SparseLm::NumParameterBlocks() const { return static_cast<int>(impl_->blocks.size()); }
int SparseLm::NumResidualBlocks() const { return static_cast<int>(impl_->residuals.size()); }

// Variables, the block ordering, the pattern of H and where each residual's products go.
void SparseLm::Impl::Setup() {
  const size_t nb = blocks.size();
  std::vector<char> used(nb, 0);
  for (const Residual& r : residuals) {
    for (const int b : r.blocks) used[static_cast<size_t>(b)] = 1;
  }
  std::vector<int> var_of(nb, -1);
  var_blocks.clear();
  for (size_t b = 0; b < nb; ++b) {
    if (used[b] && !blocks[b].constant) {
      var_of[b] = static_cast<int>(var_blocks.size());
      var_blocks.push_back(static_cast<int>(b));
    }
  }
  const int nv = static_cast<int>(var_blocks.size());

  // Block graph and its approximate minimum degree ordering.
  std::vector<std::vector<int>> adjacent(static_cast<size_t>(nv));
  for (const Residual& r : residuals) {
    for (const int a : r.blocks) {
      for (const int b : r.blocks) {
        if (a != b && var_of[a] >= 0 && var_of[b] >= 0) adjacent[var_of[a]].push_back(var_of[b]);
      }
    }
  }
  std::vector<int> graph_colptr(static_cast<size_t>(nv) + 1, 0), graph_rows;
  for (int v = 0; v < nv; ++v) {
    std::vector<int>& adj = adjacent[v];
    std::sort(adj.begin(), adj.end());
    adj.erase(std::unique(adj.begin(), adj.end()), adj.end());
    graph_rows.insert(graph_rows.end(), adj.begin(), adj.end());
    graph_colptr[v + 1] = static_cast<int>(graph_rows.size());
  }
  std::vector<int> order(static_cast<size_t>(nv)), position(static_cast<size_t>(nv));
  for (int k = 0; k < nv; ++k) order[k] = k;
  if (nv > 1 && amd_order(nv, graph_colptr.data(), graph_rows.data(), order.data(), nullptr,
                          nullptr) < AMD_OK) {
    for (int k = 0; k < nv; ++k) order[k] = k;  // the ordering only affects speed
  }
  for (int k = 0; k < nv; ++k) position[order[k]] = k;

  // Scalar columns in elimination order.
  var_tangent_at.assign(static_cast<size_t>(nv), 0);
  std::vector<int> first_col(static_cast<size_t>(nv) + 1, 0);  // by position
  for (int k = 0; k < nv; ++k)
    first_col[k + 1] = first_col[k] + blocks[var_blocks[order[k]]].tangent;
  n = first_col[nv];
  for (int v = 0; v < nv; ++v) var_tangent_at[v] = first_col[position[v]];

  // Upper-triangular pattern: the columns of the block at position k hold the rows of its
  // neighbours at lower positions (ascending), then its own rows up to the diagonal.
  std::vector<std::vector<std::pair<int, int>>> lower(
      static_cast<size_t>(nv));  // (position, offset)
  std::vector<int> lower_rows(static_cast<size_t>(nv), 0);
  for (int k = 0; k < nv; ++k) {
    std::vector<std::pair<int, int>>& l = lower[k];
    for (const int u : adjacent[order[k]]) {
      if (position[u] < k) l.emplace_back(position[u], 0);
    }
    std::sort(l.begin(), l.end());
    int offset = 0;
    for (auto& [p, off] : l) {
      off = offset;
      offset += first_col[p + 1] - first_col[p];
    }
    lower_rows[k] = offset;
  }
  colptr.assign(static_cast<size_t>(n) + 1, 0);
  for (int k = 0; k < nv; ++k) {
    const int t = first_col[k + 1] - first_col[k];
    for (int c = 0; c < t; ++c)
      colptr[first_col[k] + c + 1] = colptr[first_col[k] + c] + lower_rows[k] + c + 1;
  }
  rows.resize(static_cast<size_t>(colptr[n]));
  diagonal_at.resize(static_cast<size_t>(n));
  for (int k = 0; k < nv; ++k) {
    const int t = first_col[k + 1] - first_col[k];
    for (int c = 0; c < t; ++c) {
      int at = colptr[first_col[k] + c];
      for (const auto& [p, off] : lower[k]) {
        for (int i = first_col[p]; i < first_col[p + 1]; ++i) rows[at++] = i;
      }
      for (int i = 0; i <= c; ++i) rows[at++] = first_col[k] + i;
      diagonal_at[first_col[k] + c] = at - 1;
    }
  }

  // State copies, plus-Jacobian storage.
  var_ambient_at.assign(static_cast<size_t>(nv), 0);
  var_plus_at.assign(static_cast<size_t>(nv), -1);
  int ambient = 0, plus = 0;
  for (int v = 0; v < nv; ++v) {
    const Block& b = blocks[var_blocks[v]];
    var_ambient_at[v] = ambient;
    ambient += b.size;
    if (b.manifold) {
      var_plus_at[v] = plus;
      plus += b.size * b.tangent;
    }
  }
  x.resize(static_cast<size_t>(ambient));
  for (int v = 0; v < nv; ++v) {
    const Block& b = blocks[var_blocks[v]];
    std::copy_n(b.x, b.size, x.data() + var_ambient_at[v]);
  }
  candidate = x;
  plus_jacobians.assign(static_cast<size_t>(plus), 0.0);

  // Residual work lists.
  work.clear();
  fixed_residuals.clear();
  for (size_t i = 0; i < residuals.size(); ++i) {
    const Residual& r = residuals[i];
    Work w;
    w.index = static_cast<int>(i);
    w.m = r.cost->num_residuals();
    bool any = false;
    for (const int b : r.blocks) {
      const int v = var_of[b];
      w.var.push_back(v);
      w.at_x.push_back(v >= 0 ? x.data() + var_ambient_at[v] : blocks[b].x);
      w.at_candidate.push_back(v >= 0 ? candidate.data() + var_ambient_at[v] : blocks[b].x);
      any = any || v >= 0;
    }
    if (!any) {
      fixed_residuals.push_back(static_cast<int>(i));
      continue;
    }
    const int slots = static_cast<int>(w.var.size());
    for (int s = 0; s < slots; ++s) {
      if (w.var[s] < 0) continue;
      for (int t = s; t < slots; ++t) {
        if (w.var[t] < 0) continue;
        int lo = s, hi = t;
        if (position[w.var[lo]] > position[w.var[hi]]) std::swap(lo, hi);
        const int k = position[w.var[hi]];
        Pair p{lo, hi, first_col[k], lower_rows[k], lo == hi};
        if (!p.diagonal) {
          const auto it = std::lower_bound(lower[k].begin(), lower[k].end(),
                                           std::make_pair(position[w.var[lo]], 0));
          p.offset = it->second;
        }
        w.pairs.push_back(p);
      }
    }
    work.push_back(std::move(w));
  }
  h.assign(rows.size(), 0.0);
  damped.assign(rows.size(), 0.0);
  g.assign(static_cast<size_t>(n), 0.0);
  delta.assign(static_cast<size_t>(n), 0.0);
}

void SparseLm::Impl::PlusJacobians() {
  for (size_t v = 0; v < var_blocks.size(); ++v) {
    const Block& b = blocks[var_blocks[v]];
    if (b.manifold)
      b.manifold->PlusJacobian(x.data() + var_ambient_at[v],
                               plus_jacobians.data() + var_plus_at[v]);
  }
}

// Evaluates work[begin, end): cost into s.cost; with `jacobians`, adds J^T J into hv and J^T r
// into gv. Records the first residual that is not finite in s.failed.
void SparseLm::Impl::EvaluateRange(size_t begin, size_t end, bool at_x, bool jacobians, Scratch& s,
                                   double* hv, double* gv) {
  for (size_t i = begin; i < end; ++i) {
    const Work& w = work[i];
    const Residual& res = residuals[static_cast<size_t>(w.index)];
    const size_t slots = w.var.size();
    s.r.resize(static_cast<size_t>(w.m));
    s.jac_ptrs.assign(slots, nullptr);
    int ambient_total = 0, tangent_total = 0;
    if (jacobians) {
      for (size_t k = 0; k < slots; ++k) {
        if (w.var[k] < 0) continue;
        const Block& b = blocks[var_blocks[w.var[k]]];
        ambient_total += b.size;
        tangent_total += b.tangent;
      }
      s.jac_ambient.resize(static_cast<size_t>(w.m * ambient_total));
      s.jac_tangent.resize(static_cast<size_t>(w.m * tangent_total));
      int at = 0;
      for (size_t k = 0; k < slots; ++k) {
        if (w.var[k] < 0) continue;
        s.jac_ptrs[k] = s.jac_ambient.data() + at;
        at += w.m * blocks[var_blocks[w.var[k]]].size;
      }
    }
    const std::vector<const double*>& params = at_x ? w.at_x : w.at_candidate;
    bool ok =
        res.cost->Evaluate(params.data(), s.r.data(), jacobians ? s.jac_ptrs.data() : nullptr);
    Eigen::Map<Eigen::VectorXd> r(s.r.data(), w.m);
    ok = ok && r.allFinite();
    if (ok && jacobians)
      ok = Eigen::Map<const Eigen::VectorXd>(s.jac_ambient.data(), w.m * ambient_total).allFinite();
    if (!ok) {
      if (s.failed < 0) s.failed = w.index;
      continue;
    }
    const double sq = r.squaredNorm();
    double rho[3] = {sq, 1.0, 0.0};
    if (res.loss) res.loss->Evaluate(sq, rho);
    s.cost += 0.5 * rho[0];
    if (!jacobians) continue;

    // Tangent Jacobians, corrected for the loss as Ceres' Corrector does.
    double sqrt_rho1 = 1.0, alpha_sq_norm = 0.0, residual_scaling = 1.0;
    if (res.loss) {
      sqrt_rho1 = std::sqrt(rho[1]);
      if (sq == 0.0 || rho[2] <= 0.0) {
        residual_scaling = sqrt_rho1;
      } else {
        const double d = 1.0 + 2.0 * sq * rho[2] / rho[1];
        const double alpha = 1.0 - std::sqrt(d);
        residual_scaling = sqrt_rho1 / (1.0 - alpha);
        alpha_sq_norm = alpha / sq;
      }
    }
    s.jt.assign(slots, nullptr);
    std::vector<double*>& jt = s.jt;
    int at = 0;
    for (size_t k = 0; k < slots; ++k) {
      const int v = w.var[k];
      if (v < 0) continue;
      const Block& b = blocks[var_blocks[v]];
      jt[k] = s.jac_tangent.data() + at;
      at += w.m * b.tangent;
      Eigen::Map<RowMajor> J(jt[k], w.m, b.tangent);
      if (b.manifold) {
        TangentJacobian(s.jac_ptrs[k], plus_jacobians.data() + var_plus_at[v], w.m, b.size,
                        b.tangent, jt[k]);
      } else {
        J = Eigen::Map<const RowMajor>(s.jac_ptrs[k], w.m, b.size);
      }
      if (res.loss) {
        if (alpha_sq_norm == 0.0) {
          J *= sqrt_rho1;
        } else {
          const Eigen::RowVectorXd rtJ = r.transpose() * J;
          J = sqrt_rho1 * (J - alpha_sq_norm * r * rtJ);
        }
      }
    }
    if (res.loss) r *= residual_scaling;
    for (size_t k = 0; k < slots; ++k) {
      const int v = w.var[k];
      if (v < 0) continue;
      const int t = blocks[var_blocks[v]].tangent;
      Eigen::Map<Eigen::VectorXd>(gv + var_tangent_at[v], t).noalias() +=
          Eigen::Map<const RowMajor>(jt[k], w.m, t).transpose() * r;
    }
    for (const Pair& p : w.pairs) {
      AddPair(jt[p.lo], jt[p.hi], w.m, blocks[var_blocks[w.var[p.lo]]].tangent,
              blocks[var_blocks[w.var[p.hi]]].tangent, p.diagonal, hv, colptr.data() + p.col,
              p.offset, s.pair_buffer);
    }
  }
}

double SparseLm::Impl::Linearize(int threads, int* failed) {
  PlusJacobians();
  std::fill(h.begin(), h.end(), 0.0);
  std::fill(g.begin(), g.end(), 0.0);
  const int nt = std::max(1, std::min<int>(threads, static_cast<int>(work.size() / 64) + 1));
  if (scratch.size() < static_cast<size_t>(nt)) scratch.resize(static_cast<size_t>(nt));
  for (int t = 0; t < nt; ++t) {
    scratch[t].cost = 0.0;
    scratch[t].failed = -1;
  }
  if (nt == 1) {
    EvaluateRange(0, work.size(), true, true, scratch[0], h.data(), g.data());
  } else {
    std::vector<std::thread> pool;
    const size_t chunk = (work.size() + nt - 1) / nt;
    for (int t = 1; t < nt; ++t) {
      scratch[t].h.resize(h.size());
      scratch[t].g.resize(g.size());
      std::fill(scratch[t].h.begin(), scratch[t].h.end(), 0.0);
      std::fill(scratch[t].g.begin(), scratch[t].g.end(), 0.0);
    }
    for (int t = 1; t < nt; ++t) {
      pool.emplace_back([&, t] {
        EvaluateRange(t * chunk, std::min(work.size(), (t + 1) * chunk), true, true, scratch[t],
                      scratch[t].h.data(), scratch[t].g.data());
      });
    }
    EvaluateRange(0, std::min(work.size(), chunk), true, true, scratch[0], h.data(), g.data());
    for (std::thread& th : pool) th.join();
    for (int t = 1; t < nt; ++t) {
      Eigen::Map<Eigen::VectorXd>(h.data(), static_cast<Eigen::Index>(h.size())) +=
          Eigen::Map<const Eigen::VectorXd>(scratch[t].h.data(),
                                            static_cast<Eigen::Index>(h.size()));
      Eigen::Map<Eigen::VectorXd>(g.data(), n) +=
          Eigen::Map<const Eigen::VectorXd>(scratch[t].g.data(), n);
    }
  }
  double cost = 0.0;
  *failed = -1;
  for (int t = 0; t < nt; ++t) {
    cost += scratch[t].cost;
    if (scratch[t].failed >= 0 && *failed < 0) *failed = scratch[t].failed;
  }
  return cost;
}

double SparseLm::Impl::CostAt(const std::vector<double>& values, int threads) {
  const bool at_x = &values == &x;
  const int nt = std::max(1, std::min<int>(threads, static_cast<int>(work.size() / 64) + 1));
  if (scratch.size() < static_cast<size_t>(nt)) scratch.resize(static_cast<size_t>(nt));
  for (int t = 0; t < nt; ++t) {
    scratch[t].cost = 0.0;
    scratch[t].failed = -1;
  }
  const size_t chunk = (work.size() + nt - 1) / nt;
  std::vector<std::thread> pool;
  for (int t = 1; t < nt; ++t) {
    pool.emplace_back([&, t] {
      EvaluateRange(t * chunk, std::min(work.size(), (t + 1) * chunk), at_x, false, scratch[t],
                    nullptr, nullptr);
    });
  }
  EvaluateRange(0, std::min(work.size(), chunk), at_x, false, scratch[0], nullptr, nullptr);
  for (std::thread& th : pool) th.join();
  double cost = 0.0;
  for (int t = 0; t < nt; ++t) {
    if (scratch[t].failed >= 0) return std::numeric_limits<double>::max();
    cost += scratch[t].cost;
  }
  return cost;
}

double SparseLm::Impl::QuadraticForm(const std::vector<double>& v) const {
  double q = 0.0;
  for (int j = 0; j < n; ++j) {
    double col = 0.0;
    for (int p = colptr[j]; p < colptr[j + 1] - 1; ++p) col += h[p] * v[rows[p]];
    q += v[j] * (2.0 * col + h[colptr[j + 1] - 1] * v[j]);
  }
  return q;
}

void SparseLm::Impl::Multiply(const std::vector<double>& damping, const std::vector<double>& v,
                              std::vector<double>& y) const {
  for (int j = 0; j < n; ++j) y[j] = (h[colptr[j + 1] - 1] + damping[j]) * v[j];
  for (int j = 0; j < n; ++j) {
    double acc = 0.0;
    const double vj = v[j];
    for (int p = colptr[j]; p < colptr[j + 1] - 1; ++p) {
      y[rows[p]] += h[p] * vj;
      acc += h[p] * v[rows[p]];
    }
    y[j] += acc;
  }
}

int SparseLm::Impl::Pcg(LinearSolver& factor, const std::vector<double>& damping,
                        const std::vector<double>& b, double tolerance, int max_iterations,
                        std::vector<double>& out) const {
  using Vec = Eigen::Map<Eigen::VectorXd>;
  std::vector<double> r(b), z(static_cast<size_t>(n)), p(static_cast<size_t>(n)),
      ap(static_cast<size_t>(n));
  Vec xv(out.data(), n), rv(r.data(), n), zv(z.data(), n), pv(p.data(), n), apv(ap.data(), n);
  const double b_norm = rv.norm();
  xv.setZero();
  if (b_norm == 0.0) return 0;
  factor.Solve(r.data(), z.data());
  pv = zv;
  double rz = rv.dot(zv);
  for (int k = 1; k <= max_iterations; ++k) {
    Multiply(damping, p, ap);
    const double pap = pv.dot(apv);
    if (!(pap > 0.0) || !std::isfinite(rz)) return -1;
    const double alpha = rz / pap;
    xv += alpha * pv;
    rv -= alpha * apv;
    if (rv.norm() <= tolerance * b_norm) return k;
    factor.Solve(r.data(), z.data());
    const double rz_next = rv.dot(zv);
    pv = zv + (rz_next / rz) * pv;
    rz = rz_next;
  }
  return -1;
}

SparseLmSummary SparseLm::Solve(const SparseLmOptions& options) {
  Impl& m = *impl_;
  const auto t0 = Clock::now();
  SparseLmSummary summary;
  m.Setup();
  summary.num_variables = m.n;
  const int threads = std::max(1, options.num_threads);

  // Residuals on constant blocks only: a fixed cost, as Ceres sets them aside.
  double fixed_cost = 0.0;
  for (const int i : m.fixed_residuals) {
    const Impl::Residual& r = m.residuals[static_cast<size_t>(i)];
    std::vector<const double*> params;
    for (const int b : r.blocks) params.push_back(m.blocks[b].x);
    std::vector<double> res(static_cast<size_t>(r.cost->num_residuals()));
    const bool ok = r.cost->Evaluate(params.data(), res.data(), nullptr);
    const double sq =
        Eigen::Map<const Eigen::VectorXd>(res.data(), static_cast<Eigen::Index>(res.size()))
            .squaredNorm();
    if (!ok || !std::isfinite(sq)) {
      summary.failed_residual = i;
      summary.message = "residual block " + std::to_string(i) + " is not finite";
      summary.total_time_s = Since(t0);
      return summary;
    }
    double rho[3] = {sq, 1.0, 0.0};
    if (r.loss) r.loss->Evaluate(sq, rho);
    fixed_cost += 0.5 * rho[0];
  }
  auto finish = [&](SparseLmSummary::Termination t, const std::string& message, double cost) {
    summary.termination = t;
    summary.message = message;
    summary.final_cost = cost + fixed_cost;
    for (size_t v = 0; v < m.var_blocks.size(); ++v) {
      const Impl::Block& b = m.blocks[m.var_blocks[v]];
      std::copy_n(m.x.data() + m.var_ambient_at[v], b.size, b.x);
    }
    summary.total_time_s = Since(t0);
    return summary;
  };
  if (m.work.empty()) {
    summary.initial_cost = fixed_cost;
    return finish(SparseLmSummary::Termination::kConvergence, "no variable parameter blocks", 0.0);
  }

  SparseFactorization kind = options.factorization;
  if (kind == SparseFactorization::kByFill) {
    kind = SparseFactorization::kEigenSimplicial;
    if (m.n >= options.by_fill_min_variables) {
      // The simplicial analysis is cheap and counts the factor's nonzeros and flops.
      CholmodSolver probe(CHOLMOD_SIMPLICIAL);
      if (probe.Analyze(m.n, m.colptr.data(), m.rows.data()) &&
          probe.FlopsPerNonzero() >= options.supernodal_flops_per_nonzero) {
        kind = SparseFactorization::kCholmodSupernodal;
      }
    }
  }
  summary.linear_solver = kind == SparseFactorization::kCholmodAuto         ? "cholmod_auto"
                          : kind == SparseFactorization::kCholmodSupernodal ? "cholmod_supernodal"
                          : kind == SparseFactorization::kCholmodSimplicial ? "cholmod_simplicial"
                                                                            : "eigen_simplicial";
  std::unique_ptr<LinearSolver> solver = MakeLinearSolver(kind);
  if (!solver->Analyze(m.n, m.colptr.data(), m.rows.data())) {
    return finish(SparseLmSummary::Termination::kFailure, "symbolic factorization failed", 0.0);
  }
  summary.setup_time_s = Since(t0);
  summary.factor_nonzeros = solver->FactorNonzeros();
  const int pcg_budget = options.pcg_max_iterations;

  // Gradient max norm as Ceres measures it: |x - Plus(x, -g)|_inf in the ambient space.
  std::vector<double> scratch_block;
  auto gradient_max_norm = [&]() {
    double mx = 0.0;
    for (size_t v = 0; v < m.var_blocks.size(); ++v) {
      const Impl::Block& b = m.blocks[m.var_blocks[v]];
      const double* xv = m.x.data() + m.var_ambient_at[v];
      Eigen::VectorXd minus_g =
          -Eigen::Map<const Eigen::VectorXd>(m.g.data() + m.var_tangent_at[v], b.tangent);
      scratch_block.resize(static_cast<size_t>(b.size));
      if (b.manifold) {
        b.manifold->Plus(xv, minus_g.data(), scratch_block.data());
      } else {
        for (int i = 0; i < b.size; ++i) scratch_block[i] = xv[i] + minus_g[i];
      }
      for (int i = 0; i < b.size; ++i) mx = std::max(mx, std::abs(xv[i] - scratch_block[i]));
    }
    return mx;
  };

  auto te = Clock::now();
  int failed = -1;
  double cost = m.Linearize(threads, &failed);
  summary.evaluation_time_s += Since(te);
  summary.initial_cost = cost + fixed_cost;
  if (failed >= 0) {
    summary.failed_residual = failed;
    return finish(
        SparseLmSummary::Termination::kFailure,
        "residual block " + std::to_string(failed) + " is not finite at the initial point", cost);
  }
  // Jacobi scaling from the first Jacobian, as Ceres fixes it at iteration 0.
  m.jacobi_scale2.resize(static_cast<size_t>(m.n));
  for (int j = 0; j < m.n; ++j) {
    const double s = 1.0 / (1.0 + std::sqrt(m.h[m.diagonal_at[j]]));
    m.jacobi_scale2[j] = s * s;
  }
  if (gradient_max_norm() <= options.gradient_tolerance) {
    return finish(SparseLmSummary::Termination::kConvergence, "gradient tolerance reached", cost);
  }

  // Gauss-Newton first: start nearly undamped and fall back to the usual radius at the first step
  // that the quadratic model predicts poorly.
  bool gauss_newton = options.gauss_newton_first;
  double radius =
      gauss_newton ? options.max_trust_region_radius : options.initial_trust_region_radius;
  double decrease_factor = 2.0;
  double x_norm = -1.0;  // as in Ceres: only known after the first accepted step
  int invalid_steps = 0;
  std::vector<double> minus_g(static_cast<size_t>(m.n)), damping(static_cast<size_t>(m.n));
  bool have_factor = false;
  std::vector<double> scaled_step, backup;
  while (true) {
    if (summary.iterations >= options.max_iterations) {
      return finish(SparseLmSummary::Termination::kNoConvergence,
                    "maximum number of iterations reached: " + std::to_string(summary.iterations),
                    cost);
    }
    ++summary.iterations;

    // (H + D / radius) delta = -g: exactly with a new factorization, or by conjugate gradients
    // preconditioned with the factorization of an earlier iteration when that converges quickly.
    const auto tl = Clock::now();
    for (int j = 0; j < m.n; ++j) {
      const double d = m.h[m.diagonal_at[j]];
      const double scaled =
          std::clamp(d * m.jacobi_scale2[j], options.min_lm_diagonal, options.max_lm_diagonal);
      damping[j] = scaled / m.jacobi_scale2[j] / radius;
    }
    for (int j = 0; j < m.n; ++j) minus_g[j] = -m.g[j];
    bool valid = false;
    if (have_factor && options.reuse_factorization) {
      const int it = m.Pcg(*solver, damping, minus_g, options.pcg_tolerance, pcg_budget, m.delta);
      valid = it >= 0;
      if (valid) summary.pcg_iterations += it;
    }
    if (!valid) {
      std::copy(m.h.begin(), m.h.end(), m.damped.begin());
      for (int j = 0; j < m.n; ++j) m.damped[m.diagonal_at[j]] += damping[j];
      have_factor = solver->Factorize(m.damped.data());
      ++summary.factorizations;
      valid = have_factor;
      if (valid) solver->Solve(minus_g.data(), m.delta.data());
    }
    double model_change = 0.0;
    if (valid) {
      const Eigen::Map<const Eigen::VectorXd> dv(m.delta.data(), m.n), gv(m.g.data(), m.n);
      valid = dv.allFinite();
      if (valid) model_change = -(gv.dot(dv) + 0.5 * m.QuadraticForm(m.delta));
      valid = valid && model_change > 0.0;
    }
    summary.linear_solver_time_s += Since(tl);
    if (!valid && gauss_newton) {  // e.g. H is singular without damping
      gauss_newton = false;
      radius = options.initial_trust_region_radius;
      continue;
    }
    if (!valid) {
      if (++invalid_steps >= options.max_consecutive_invalid_steps) {
        return finish(SparseLmSummary::Termination::kFailure, "too many consecutive invalid steps",
                      cost);
      }
      radius /= decrease_factor;
      decrease_factor *= 2.0;
      if (radius <= options.min_trust_region_radius) {
        return finish(SparseLmSummary::Termination::kConvergence,
                      "minimum trust region radius reached", cost);
      }
      continue;
    }
    invalid_steps = 0;

    // Candidate point x [+] t delta and its cost.
    te = Clock::now();
    double step_sq = 0.0;
    auto trial = [&](double t) {
      step_sq = 0.0;
      for (size_t v = 0; v < m.var_blocks.size(); ++v) {
        const Impl::Block& b = m.blocks[m.var_blocks[v]];
        const double* xv = m.x.data() + m.var_ambient_at[v];
        double* cv = m.candidate.data() + m.var_ambient_at[v];
        const double* dv = m.delta.data() + m.var_tangent_at[v];
        scaled_step.assign(dv, dv + b.tangent);
        if (t != 1.0) {
          for (double& e : scaled_step) e *= t;
        }
        if (b.manifold) {
          b.manifold->Plus(xv, scaled_step.data(), cv);
        } else {
          for (int i = 0; i < b.size; ++i) cv[i] = xv[i] + scaled_step[i];
        }
        for (int i = 0; i < b.size; ++i) step_sq += (cv[i] - xv[i]) * (cv[i] - xv[i]);
      }
      return m.CostAt(m.candidate, threads);
    };
    double candidate_cost = trial(1.0);
    const double quality = (cost - candidate_cost) / model_change;
    // Along delta the cost fell clearly more than the model said: its curvature there is below
    // the Gauss-Newton one (large residuals). Extrapolate with the parabola through the cost, its
    // slope g.delta and the trial, while that keeps lowering the cost.
    if (options.max_step_extension > 1.0 && quality > options.step_extension_quality) {
      const double slope = Eigen::Map<const Eigen::VectorXd>(m.g.data(), m.n)
                               .dot(Eigen::Map<const Eigen::VectorXd>(m.delta.data(), m.n));
      double t_best = 1.0, f_best = candidate_cost;
      backup = m.candidate;
      double step_sq_best = step_sq;
      for (int k = 0; k < 3 && slope < 0.0; ++k) {
        const double curvature = 2.0 * (f_best - cost - slope * t_best) / (t_best * t_best);
        double t = curvature > 0.0 ? -slope / curvature : options.max_step_extension;
        t = std::min(t, options.max_step_extension);
        if (t <= t_best * 1.05) break;
        const double f = trial(t);
        ++summary.step_extensions;
        if (!(f < f_best)) break;
        t_best = t;
        f_best = f;
        backup = m.candidate;
        step_sq_best = step_sq;
      }
      if (t_best > 1.0) {
        m.candidate.swap(backup);
        for (Impl::Work& w : m.work) {  // the pointers of at_candidate must follow the buffer
          for (size_t k = 0; k < w.var.size(); ++k) {
            if (w.var[k] >= 0) w.at_candidate[k] = m.candidate.data() + m.var_ambient_at[w.var[k]];
          }
        }
      } else {
        backup.swap(m.candidate);
        for (Impl::Work& w : m.work) {
          for (size_t k = 0; k < w.var.size(); ++k) {
            if (w.var[k] >= 0) w.at_candidate[k] = m.candidate.data() + m.var_ambient_at[w.var[k]];
          }
        }
      }
      candidate_cost = f_best;
      step_sq = step_sq_best;
    }
    summary.evaluation_time_s += Since(te);

    if (std::sqrt(step_sq) <=
        options.parameter_tolerance * (x_norm + options.parameter_tolerance)) {
      return finish(SparseLmSummary::Termination::kConvergence, "parameter tolerance reached",
                    cost);
    }
    const double cost_change = cost - candidate_cost;
    if (std::abs(cost_change) <= options.function_tolerance * cost) {
      // The last step's point is kept when it is lower (Ceres keeps the point before it): its
      // cost is known already.
      if (options.keep_last_decrease && candidate_cost < cost) {
        m.x.swap(m.candidate);
        cost = candidate_cost;
      }
      return finish(SparseLmSummary::Termination::kConvergence, "function tolerance reached", cost);
    }
    if (quality > options.min_relative_decrease) {
      m.x.swap(m.candidate);  // the residuals' pointers follow: swap them too
      for (Impl::Work& w : m.work) w.at_x.swap(w.at_candidate);
      x_norm = Eigen::Map<const Eigen::VectorXd>(m.x.data(), static_cast<Eigen::Index>(m.x.size()))
                   .norm();
      te = Clock::now();
      cost = m.Linearize(threads, &failed);
      summary.evaluation_time_s += Since(te);
      if (failed >= 0) {
        summary.failed_residual = failed;
        return finish(SparseLmSummary::Termination::kFailure,
                      "residual block " + std::to_string(failed) + " is not finite", cost);
      }
      ++summary.successful_steps;
      if (gauss_newton) ++summary.gauss_newton_steps;
      if (gauss_newton && quality < options.gauss_newton_min_quality) {
        gauss_newton = false;
        radius = options.initial_trust_region_radius;
      } else {
        radius = std::min(options.max_trust_region_radius,
                          radius / std::max(1.0 / 3.0, 1.0 - std::pow(2.0 * quality - 1.0, 3)));
      }
      decrease_factor = 2.0;
      if (gradient_max_norm() <= options.gradient_tolerance) {
        return finish(SparseLmSummary::Termination::kConvergence, "gradient tolerance reached",
                      cost);
      }
    } else if (gauss_newton) {
      gauss_newton = false;
      radius = options.initial_trust_region_radius;
      have_factor = false;  // the undamped factor preconditions the damped system poorly
    } else {
      radius /= decrease_factor;
      decrease_factor *= 2.0;
      if (radius <= options.min_trust_region_radius) {
        return finish(SparseLmSummary::Termination::kConvergence,
                      "minimum trust region radius reached", cost);
      }
    }
  }
}

}  // namespace fusemap
