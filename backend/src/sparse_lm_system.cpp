#include "sparse_lm_system.h"

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <limits>
#include <thread>

#include "fusemap/core/error.h"

namespace fusemap {
namespace {

using RowMajor = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
using ColMajor = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic>;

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

SparseLm::SparseLm() : impl_(std::make_unique<sparse_lm::BlockSystem>()) {}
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

void sparse_lm::BlockSystem::PlusJacobians() {
  for (size_t v = 0; v < var_blocks.size(); ++v) {
    const Block& b = blocks[var_blocks[v]];
    if (b.manifold)
      b.manifold->PlusJacobian(x.data() + var_ambient_at[v],
                               plus_jacobians.data() + var_plus_at[v]);
  }
}

namespace {

using System = sparse_lm::BlockSystem;

// Sizes the ambient and tangent Jacobian scratch of one residual and points jac_ptrs at the
// ambient rows of each variable slot; returns the ambient width.
int PrepareJacobians(const System& sys, const System::Work& w, System::Scratch& s) {
  const size_t slots = w.var.size();
  int ambient_total = 0, tangent_total = 0;
  for (size_t k = 0; k < slots; ++k) {
    if (w.var[k] < 0) continue;
    const System::Block& b = sys.blocks[sys.var_blocks[w.var[k]]];
    ambient_total += b.size;
    tangent_total += b.tangent;
  }
  s.jac_ambient.resize(static_cast<size_t>(w.m * ambient_total));
  s.jac_tangent.resize(static_cast<size_t>(w.m * tangent_total));
  int at = 0;
  for (size_t k = 0; k < slots; ++k) {
    if (w.var[k] < 0) continue;
    s.jac_ptrs[k] = s.jac_ambient.data() + at;
    at += w.m * sys.blocks[sys.var_blocks[w.var[k]]].size;
  }
  return ambient_total;
}

// The loss correction of Ceres' Corrector for a residual of squared norm sq.
struct LossCorrection {
  double sqrt_rho1 = 1.0, alpha_sq_norm = 0.0, residual_scaling = 1.0;
};

LossCorrection CorrectionOf(double sq, const double rho[3]) {
  LossCorrection c;
  c.sqrt_rho1 = std::sqrt(rho[1]);
  if (sq == 0.0 || rho[2] <= 0.0) {
    c.residual_scaling = c.sqrt_rho1;
  } else {
    const double d = 1.0 + 2.0 * sq * rho[2] / rho[1];
    const double alpha = 1.0 - std::sqrt(d);
    c.residual_scaling = c.sqrt_rho1 / (1.0 - alpha);
    c.alpha_sq_norm = alpha / sq;
  }
  return c;
}

// Tangent Jacobians of each variable slot into s.jt, corrected for the loss when there is one.
void TangentJacobians(const System& sys, const System::Work& w, bool loss, const LossCorrection& c,
                      const Eigen::Map<Eigen::VectorXd>& r, System::Scratch& s) {
  const size_t slots = w.var.size();
  s.jt.assign(slots, nullptr);
  std::vector<double*>& jt = s.jt;
  int at = 0;
  for (size_t k = 0; k < slots; ++k) {
    const int v = w.var[k];
    if (v < 0) continue;
    const System::Block& b = sys.blocks[sys.var_blocks[v]];
    jt[k] = s.jac_tangent.data() + at;
    at += w.m * b.tangent;
    Eigen::Map<RowMajor> J(jt[k], w.m, b.tangent);
    if (b.manifold) {
      TangentJacobian(s.jac_ptrs[k], sys.plus_jacobians.data() + sys.var_plus_at[v], w.m, b.size,
                      b.tangent, jt[k]);
    } else {
      J = Eigen::Map<const RowMajor>(s.jac_ptrs[k], w.m, b.size);
    }
    if (loss) {
      if (c.alpha_sq_norm == 0.0) {
        J *= c.sqrt_rho1;
      } else {
        const Eigen::RowVectorXd rtJ = r.transpose() * J;
        J = c.sqrt_rho1 * (J - c.alpha_sq_norm * r * rtJ);
      }
    }
  }
}

// J^T r into gv and J^T J into hv, pair by pair.
void AccumulateNormalEquations(const System& sys, const System::Work& w,
                               const Eigen::Map<Eigen::VectorXd>& r, System::Scratch& s, double* hv,
                               double* gv) {
  const std::vector<double*>& jt = s.jt;
  for (size_t k = 0; k < w.var.size(); ++k) {
    const int v = w.var[k];
    if (v < 0) continue;
    const int t = sys.blocks[sys.var_blocks[v]].tangent;
    Eigen::Map<Eigen::VectorXd>(gv + sys.var_tangent_at[v], t).noalias() +=
        Eigen::Map<const RowMajor>(jt[k], w.m, t).transpose() * r;
  }
  for (const System::Pair& p : w.pairs) {
    AddPair(jt[p.lo], jt[p.hi], w.m, sys.blocks[sys.var_blocks[w.var[p.lo]]].tangent,
            sys.blocks[sys.var_blocks[w.var[p.hi]]].tangent, p.diagonal, hv,
            sys.colptr.data() + p.col, p.offset, s.pair_buffer);
  }
}

}  // namespace

// Evaluates work[begin, end): cost into s.cost; with `jacobians`, adds J^T J into hv and J^T r
// into gv. Records the first residual that is not finite in s.failed.
void sparse_lm::BlockSystem::EvaluateRange(size_t begin, size_t end, bool at_x, bool jacobians,
                                           Scratch& s, double* hv, double* gv) {
  for (size_t i = begin; i < end; ++i) {
    const Work& w = work[i];
    const Residual& res = residuals[static_cast<size_t>(w.index)];
    s.r.resize(static_cast<size_t>(w.m));
    s.jac_ptrs.assign(w.var.size(), nullptr);
    const int ambient_total = jacobians ? PrepareJacobians(*this, w, s) : 0;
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
    const LossCorrection c = res.loss ? CorrectionOf(sq, rho) : LossCorrection{};
    TangentJacobians(*this, w, res.loss != nullptr, c, r, s);
    if (res.loss) r *= c.residual_scaling;
    AccumulateNormalEquations(*this, w, r, s, hv, gv);
  }
}

double sparse_lm::BlockSystem::Linearize(int threads, int* failed) {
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

double sparse_lm::BlockSystem::CostAt(const std::vector<double>& values, int threads) {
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

double sparse_lm::BlockSystem::QuadraticForm(const std::vector<double>& v) const {
  double q = 0.0;
  for (int j = 0; j < n; ++j) {
    double col = 0.0;
    for (int p = colptr[j]; p < colptr[j + 1] - 1; ++p) col += h[p] * v[rows[p]];
    q += v[j] * (2.0 * col + h[colptr[j + 1] - 1] * v[j]);
  }
  return q;
}

void sparse_lm::BlockSystem::Multiply(const std::vector<double>& damping,
                                      const std::vector<double>& v, std::vector<double>& y) const {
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

int sparse_lm::BlockSystem::Pcg(sparse_lm::LinearSolver& factor, const std::vector<double>& damping,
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

}  // namespace fusemap
