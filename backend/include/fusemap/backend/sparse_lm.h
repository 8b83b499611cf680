// fusemap's own Levenberg-Marquardt solver for its graphs: it evaluates the same
// ceres::CostFunction, ceres::LossFunction and ceres::Manifold objects a ceres::Problem would,
// but assembles the damped normal equations H = J^T J, g = J^T r directly in block-sparse form
// (one dense block per pair of parameter blocks that share a residual), orders the blocks once
// (approximate minimum degree on the block graph), reuses that symbolic analysis for every
// iteration, and factors H with CHOLMOD or Eigen.
//
// The trust-region rules are Ceres' Levenberg-Marquardt ones: Jacobi scaling fixed at the start,
// damping diag(J^T J) / radius clamped to [min_lm_diagonal, max_lm_diagonal] in the scaled
// variables, initial radius 1e4, the radius update of Ceres' LevenbergMarquardtStrategy, a step
// accepted when its relative decrease exceeds min_relative_decrease, and the function, gradient
// and parameter tolerances and consecutive-invalid-step limit as Ceres defines them. Robust losses
// are applied as Ceres' Corrector does (residual and Jacobian rescaled so that the Gauss-Newton
// model matches the robustified cost to second order). Three options depart from Ceres, each
// keeping the trust region's safeguards: Gauss-Newton first steps (gauss_newton_first, set by
// MakeSparseLmOptions), extended steps when the decrease beats the model (on by default), and
// conjugate gradients on a reused factorization (reuse_factorization, off by default).
//
// Non-finite values: a residual or Jacobian that is not finite (or an Evaluate() that fails) at an
// accepted point stops the solve with kFailure and `failed_residual` naming the residual block;
// at a trial point it makes the step unsuccessful, as in Ceres.
#pragma once

#include <ceres/cost_function.h>
#include <ceres/loss_function.h>
#include <ceres/manifold.h>

#include <memory>
#include <string>
#include <vector>

namespace fusemap {
namespace sparse_lm {
struct BlockSystem;  // backend/src/sparse_lm_system.h
}

enum class SparseFactorization {
  kCholmodAuto,        ///< CHOLMOD, supernodal when the factor is dense enough (its own rule)
  kCholmodSupernodal,  ///< CHOLMOD, supernodal (BLAS on dense fronts)
  kCholmodSimplicial,  ///< CHOLMOD, simplicial LDL^T
  kEigenSimplicial,    ///< Eigen's SimplicialLDLT
  /// Eigen's SimplicialLDLT, or CHOLMOD supernodal when the system has at least
  /// by_fill_min_variables variables and its factor at least supernodal_flops_per_nonzero
  /// (measured here: simplicial wins below ~100, as for key-frame chains with a few loops;
  /// supernodal from ~150, as for long drives whose streets close loops again and again).
  kByFill,
};

struct SparseLmOptions {
  int max_iterations = 100;
  double function_tolerance = 1e-6;
  double gradient_tolerance = 1e-10;
  double parameter_tolerance = 1e-8;
  double initial_trust_region_radius = 1e4;
  double max_trust_region_radius = 1e16;
  double min_trust_region_radius = 1e-32;
  double min_relative_decrease = 1e-3;
  double min_lm_diagonal = 1e-6;
  double max_lm_diagonal = 1e32;
  int max_consecutive_invalid_steps = 5;
  SparseFactorization factorization = SparseFactorization::kCholmodAuto;
  int by_fill_min_variables = 40000;
  double supernodal_flops_per_nonzero = 150.0;
  int num_threads = 1;  ///< residual evaluation and assembly
  /// Solve the damped system by conjugate gradients preconditioned with the last factorization
  /// (of an earlier iteration's H + D), factoring anew only when that does not reach
  /// |residual| <= pcg_tolerance |g| within pcg_max_iterations.
  bool reuse_factorization = false;
  double pcg_tolerance = 1e-2;
  int pcg_max_iterations = 10;
  /// When a step's relative decrease exceeds step_extension_quality (the cost fell more than the
  /// quadratic model predicted), up to three longer steps t * delta, t <= max_step_extension, are
  /// tried along the same direction (parabola through the cost, its slope and the last trial);
  /// the trust region itself is updated from the step t = 1 as Ceres would. 1 switches it off.
  double step_extension_quality = 1.25;
  /// Start at max_trust_region_radius (Gauss-Newton steps) and drop to
  /// initial_trust_region_radius, continuing as Ceres does, at the first step whose relative
  /// decrease is below gauss_newton_min_quality (or that is rejected). Good initial guesses then
  /// converge in a few undamped steps.
  bool gauss_newton_first = false;
  /// 0.1: a poorly predicted step ends the undamped phase even when it lowered the cost. 0
  /// (pose graphs): only a rejected or invalid step does, i.e. damping only when it must.
  double gauss_newton_min_quality = 0.1;
  /// At the function tolerance, end at the last trial point when it is lower than the current
  /// one (its cost is known); Ceres ends at the current one.
  bool keep_last_decrease = false;
  double max_step_extension = 64.0;
};

struct SparseLmSummary {
  enum class Termination { kConvergence, kNoConvergence, kFailure };
  Termination termination = Termination::kFailure;
  std::string message;
  int iterations = 0;  ///< successful and unsuccessful, as Ceres counts them
  int successful_steps = 0;
  int gauss_newton_steps = 0;  ///< accepted steps taken undamped (gauss_newton_first)
  double initial_cost = 0.0;   ///< 1/2 sum rho(|r|^2)
  double final_cost = 0.0;
  double linear_solver_time_s = 0.0;  ///< damping, factorization and back-substitution
  double evaluation_time_s = 0.0;     ///< residuals, Jacobians and assembly of H and g
  double total_time_s = 0.0;          ///< including the symbolic analysis
  int failed_residual = -1;           ///< index of the residual block that was not finite
  int factorizations = 0;             ///< numeric Cholesky factorizations
  int pcg_iterations = 0;             ///< preconditioned CG iterations on reused factorizations
  int step_extensions = 0;            ///< extra cost evaluations along extended steps
  int num_variables = 0;              ///< tangent dimension of the variable blocks
  long long factor_nonzeros = 0;      ///< in the Cholesky factor
  std::string linear_solver;          ///< "cholmod_supernodal", "eigen_simplicial", ...
  double setup_time_s = 0.0;          ///< ordering, pattern of H and symbolic factorization
};

class SparseLm {
 public:
  SparseLm();
  ~SparseLm();
  SparseLm(const SparseLm&) = delete;
  SparseLm& operator=(const SparseLm&) = delete;

  /// Registers the parameter block at `x` (ambient size `size`); the manifold, when given, must
  /// outlive the solver. Returns the block's index. The values at `x` are read at Solve() and
  /// receive the solution.
  int AddParameterBlock(double* x, int size, const ceres::Manifold* manifold = nullptr);
  /// Holds a block at its value.
  void SetParameterBlockConstant(int block);
  /// Registers a residual block on the given parameter blocks (by index, in the cost function's
  /// order); the cost and loss (may be null) must outlive the solver. Returns its index.
  int AddResidualBlock(const ceres::CostFunction* cost, const ceres::LossFunction* loss,
                       const std::vector<int>& blocks);

  int NumParameterBlocks() const;
  int NumResidualBlocks() const;

  /// Minimizes 1/2 sum rho(|r|^2) from the current values of the blocks and writes the result
  /// back to them (the last accepted point, also on failure).
  SparseLmSummary Solve(const SparseLmOptions& options);

 private:
  std::unique_ptr<sparse_lm::BlockSystem> impl_;
};

}  // namespace fusemap
