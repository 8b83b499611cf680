// SparseLm's block system (internal to the backend library): the registered blocks and
// residuals, and per solve the variables, the ordering, the block-sparse pattern of
// H = J^T J, and the evaluation of residuals, Jacobians, H and g over threads. The
// Levenberg-Marquardt loop that drives it is in sparse_lm.cpp, the factorizations in
// sparse_linear_solver.cpp.
#pragma once

#include <ceres/cost_function.h>
#include <ceres/loss_function.h>
#include <ceres/manifold.h>

#include <vector>

#include "fusemap/backend/sparse_lm.h"
#include "sparse_linear_solver.h"

namespace fusemap::sparse_lm {

struct BlockSystem {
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
  int Pcg(sparse_lm::LinearSolver& factor, const std::vector<double>& damping,
          const std::vector<double>& b, double tolerance, int max_iterations,
          std::vector<double>& out) const;
};

}  // namespace fusemap::sparse_lm
