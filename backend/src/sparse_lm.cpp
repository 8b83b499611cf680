// The Levenberg-Marquardt loop of SparseLm (the rules in sparse_lm.h): the choice of factorization,
// the damped step, the trial points and the trust-region update. The block system it drives is
// sparse_lm_system.h.
#include "fusemap/backend/sparse_lm.h"

#include <Eigen/Core>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <optional>

#include "fusemap/core/error.h"
#include "sparse_lm_region.h"
#include "sparse_lm_system.h"

namespace fusemap {
namespace {

using Clock = std::chrono::steady_clock;
double Since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

using Termination = SparseLmSummary::Termination;

const char* FactorizationName(SparseFactorization kind) {
  return kind == SparseFactorization::kCholmodAuto         ? "cholmod_auto"
         : kind == SparseFactorization::kCholmodSupernodal ? "cholmod_supernodal"
         : kind == SparseFactorization::kCholmodSimplicial ? "cholmod_simplicial"
                                                           : "eigen_simplicial";
}

// One solve: the system, the options, the summary being filled and the loop's buffers.
class LmLoop {
 public:
  LmLoop(sparse_lm::BlockSystem& m, const SparseLmOptions& o, SparseLmSummary& summary)
      : m_(m), o_(o), summary_(summary), threads_(std::max(1, o.num_threads)) {}

  SparseLmSummary Run();

 private:
  std::optional<SparseLmSummary> Start();
  std::optional<SparseLmSummary> Iterate();
  std::optional<SparseLmSummary> Accept(double quality);
  bool FixedCost();
  SparseLmSummary Finish(Termination t, const std::string& message, double cost);
  bool Prepare();
  double GradientMaxNorm();
  bool Step(double* model_change);
  double Trial(double t, double* step_sq);
  void PointResidualsAtCandidate();
  double Extend(double quality, double candidate_cost, double* step_sq);

  sparse_lm::BlockSystem& m_;
  const SparseLmOptions& o_;
  SparseLmSummary& summary_;
  const int threads_;
  const Clock::time_point t0_ = Clock::now();
  double fixed_cost_ = 0.0;
  double cost_ = 0.0;
  std::unique_ptr<sparse_lm::LinearSolver> solver_;
  sparse_lm::Region region_;
  std::vector<double> minus_g_, damping_, scaled_step_, backup_, scratch_block_;
};

// Residuals on constant blocks only: a fixed cost, as Ceres sets them aside. False (and the
// summary says which) when one of them is not finite.
bool LmLoop::FixedCost() {
  for (const int i : m_.fixed_residuals) {
    const sparse_lm::BlockSystem::Residual& r = m_.residuals[static_cast<size_t>(i)];
    std::vector<const double*> params;
    for (const int b : r.blocks) params.push_back(m_.blocks[b].x);
    std::vector<double> res(static_cast<size_t>(r.cost->num_residuals()));
    const bool ok = r.cost->Evaluate(params.data(), res.data(), nullptr);
    const double sq =
        Eigen::Map<const Eigen::VectorXd>(res.data(), static_cast<Eigen::Index>(res.size()))
            .squaredNorm();
    if (!ok || !std::isfinite(sq)) {
      summary_.failed_residual = i;
      summary_.message = "residual block " + std::to_string(i) + " is not finite";
      summary_.total_time_s = Since(t0_);
      return false;
    }
    double rho[3] = {sq, 1.0, 0.0};
    if (r.loss) r.loss->Evaluate(sq, rho);
    fixed_cost_ += 0.5 * rho[0];
  }
  return true;
}

// Writes the current point back into the caller's blocks and ends the summary.
SparseLmSummary LmLoop::Finish(Termination t, const std::string& message, double cost) {
  summary_.termination = t;
  summary_.message = message;
  summary_.final_cost = cost + fixed_cost_;
  for (size_t v = 0; v < m_.var_blocks.size(); ++v) {
    const sparse_lm::BlockSystem::Block& b = m_.blocks[m_.var_blocks[v]];
    std::copy_n(m_.x.data() + m_.var_ambient_at[v], b.size, b.x);
  }
  summary_.total_time_s = Since(t0_);
  return summary_;
}

// Chooses the factorization and analyses the pattern; false when the analysis fails.
bool LmLoop::Prepare() {
  SparseFactorization kind = o_.factorization;
  if (kind == SparseFactorization::kByFill) {
    kind = sparse_lm::ResolveByFill(m_.n, m_.colptr.data(), m_.rows.data(),
                                    o_.by_fill_min_variables, o_.supernodal_flops_per_nonzero);
  }
  summary_.linear_solver = FactorizationName(kind);
  solver_ = sparse_lm::MakeLinearSolver(kind);
  if (!solver_->Analyze(m_.n, m_.colptr.data(), m_.rows.data())) return false;
  summary_.setup_time_s = Since(t0_);
  summary_.factor_nonzeros = solver_->FactorNonzeros();
  minus_g_.resize(static_cast<size_t>(m_.n));
  damping_.resize(static_cast<size_t>(m_.n));
  return true;
}

// Gradient max norm as Ceres measures it: |x - Plus(x, -g)|_inf in the ambient space.
double LmLoop::GradientMaxNorm() {
  double mx = 0.0;
  for (size_t v = 0; v < m_.var_blocks.size(); ++v) {
    const sparse_lm::BlockSystem::Block& b = m_.blocks[m_.var_blocks[v]];
    const double* xv = m_.x.data() + m_.var_ambient_at[v];
    Eigen::VectorXd minus_g =
        -Eigen::Map<const Eigen::VectorXd>(m_.g.data() + m_.var_tangent_at[v], b.tangent);
    scratch_block_.resize(static_cast<size_t>(b.size));
    if (b.manifold) {
      b.manifold->Plus(xv, minus_g.data(), scratch_block_.data());
    } else {
      for (int i = 0; i < b.size; ++i) scratch_block_[i] = xv[i] + minus_g[i];
    }
    for (int i = 0; i < b.size; ++i) mx = std::max(mx, std::abs(xv[i] - scratch_block_[i]));
  }
  return mx;
}

// (H + D / radius) delta = -g: exactly with a new factorization, or by conjugate gradients
// preconditioned with the factorization of an earlier iteration when that converges quickly.
// False when the step is not valid (no factorization, not finite, or no predicted decrease).
bool LmLoop::Step(double* model_change) {
  const auto tl = Clock::now();
  for (int j = 0; j < m_.n; ++j) {
    const double d = m_.h[m_.diagonal_at[j]];
    const double scaled =
        std::clamp(d * m_.jacobi_scale2[j], o_.min_lm_diagonal, o_.max_lm_diagonal);
    damping_[j] = scaled / m_.jacobi_scale2[j] / region_.radius;
  }
  for (int j = 0; j < m_.n; ++j) minus_g_[j] = -m_.g[j];
  bool valid = false;
  if (region_.have_factor && o_.reuse_factorization) {
    const int it =
        m_.Pcg(*solver_, damping_, minus_g_, o_.pcg_tolerance, o_.pcg_max_iterations, m_.delta);
    valid = it >= 0;
    if (valid) summary_.pcg_iterations += it;
  }
  if (!valid) {
    std::copy(m_.h.begin(), m_.h.end(), m_.damped.begin());
    for (int j = 0; j < m_.n; ++j) m_.damped[m_.diagonal_at[j]] += damping_[j];
    region_.have_factor = solver_->Factorize(m_.damped.data());
    ++summary_.factorizations;
    valid = region_.have_factor;
    if (valid) solver_->Solve(minus_g_.data(), m_.delta.data());
  }
  *model_change = 0.0;
  if (valid) {
    const Eigen::Map<const Eigen::VectorXd> dv(m_.delta.data(), m_.n), gv(m_.g.data(), m_.n);
    valid = dv.allFinite();
    if (valid) *model_change = -(gv.dot(dv) + 0.5 * m_.QuadraticForm(m_.delta));
    valid = valid && *model_change > 0.0;
  }
  summary_.linear_solver_time_s += Since(tl);
  return valid;
}

// The candidate point x [+] t delta and its cost; `step_sq` receives |candidate - x|^2.
double LmLoop::Trial(double t, double* step_sq) {
  *step_sq = 0.0;
  for (size_t v = 0; v < m_.var_blocks.size(); ++v) {
    const sparse_lm::BlockSystem::Block& b = m_.blocks[m_.var_blocks[v]];
    const double* xv = m_.x.data() + m_.var_ambient_at[v];
    double* cv = m_.candidate.data() + m_.var_ambient_at[v];
    const double* dv = m_.delta.data() + m_.var_tangent_at[v];
    scaled_step_.assign(dv, dv + b.tangent);
    if (t != 1.0) {
      for (double& e : scaled_step_) e *= t;
    }
    if (b.manifold) {
      b.manifold->Plus(xv, scaled_step_.data(), cv);
    } else {
      for (int i = 0; i < b.size; ++i) cv[i] = xv[i] + scaled_step_[i];
    }
    for (int i = 0; i < b.size; ++i) *step_sq += (cv[i] - xv[i]) * (cv[i] - xv[i]);
  }
  return m_.CostAt(m_.candidate, threads_);
}

// The residuals' candidate pointers follow the candidate buffer after it was swapped.
void LmLoop::PointResidualsAtCandidate() {
  for (sparse_lm::BlockSystem::Work& w : m_.work) {
    for (size_t k = 0; k < w.var.size(); ++k) {
      if (w.var[k] >= 0) w.at_candidate[k] = m_.candidate.data() + m_.var_ambient_at[w.var[k]];
    }
  }
}

// Along delta the cost fell clearly more than the model said: its curvature there is below the
// Gauss-Newton one (large residuals). Extrapolates with the parabola through the cost, its slope
// g.delta and the trial, while that keeps lowering the cost; leaves the best point in the
// candidate and returns its cost.
double LmLoop::Extend(double quality, double candidate_cost, double* step_sq) {
  if (!(o_.max_step_extension > 1.0 && quality > o_.step_extension_quality)) {
    return candidate_cost;
  }
  const double slope = Eigen::Map<const Eigen::VectorXd>(m_.g.data(), m_.n)
                           .dot(Eigen::Map<const Eigen::VectorXd>(m_.delta.data(), m_.n));
  double t_best = 1.0, f_best = candidate_cost;
  backup_ = m_.candidate;
  double step_sq_best = *step_sq;
  for (int k = 0; k < 3 && slope < 0.0; ++k) {
    const double curvature = 2.0 * (f_best - cost_ - slope * t_best) / (t_best * t_best);
    double t = curvature > 0.0 ? -slope / curvature : o_.max_step_extension;
    t = std::min(t, o_.max_step_extension);
    if (t <= t_best * 1.05) break;
    const double f = Trial(t, step_sq);
    ++summary_.step_extensions;
    if (!(f < f_best)) break;
    t_best = t;
    f_best = f;
    backup_ = m_.candidate;
    step_sq_best = *step_sq;
  }
  m_.candidate.swap(backup_);  // backup_ holds the best point
  PointResidualsAtCandidate();
  *step_sq = step_sq_best;
  return f_best;
}

// Set-up, the fixed cost, the factorization's analysis, the first linearization and the
// Jacobi scaling; a summary when the solve ends there.
std::optional<SparseLmSummary> LmLoop::Start() {
  m_.Setup();
  summary_.num_variables = m_.n;
  if (!FixedCost()) return summary_;
  if (m_.work.empty()) {
    summary_.initial_cost = fixed_cost_;
    return Finish(Termination::kConvergence, "no variable parameter blocks", 0.0);
  }
  if (!Prepare()) return Finish(Termination::kFailure, "symbolic factorization failed", 0.0);

  const auto te = Clock::now();
  int failed = -1;
  cost_ = m_.Linearize(threads_, &failed);
  summary_.evaluation_time_s += Since(te);
  summary_.initial_cost = cost_ + fixed_cost_;
  if (failed >= 0) {
    summary_.failed_residual = failed;
    return Finish(
        Termination::kFailure,
        "residual block " + std::to_string(failed) + " is not finite at the initial point", cost_);
  }
  // Jacobi scaling from the first Jacobian, as Ceres fixes it at iteration 0.
  m_.jacobi_scale2.resize(static_cast<size_t>(m_.n));
  for (int j = 0; j < m_.n; ++j) {
    const double s = 1.0 / (1.0 + std::sqrt(m_.h[m_.diagonal_at[j]]));
    m_.jacobi_scale2[j] = s * s;
  }
  if (GradientMaxNorm() <= o_.gradient_tolerance) {
    return Finish(Termination::kConvergence, "gradient tolerance reached", cost_);
  }
  region_.gauss_newton = o_.gauss_newton_first;
  region_.radius =
      region_.gauss_newton ? o_.max_trust_region_radius : o_.initial_trust_region_radius;
  return std::nullopt;
}

// The candidate becomes the point: relinearize there and update the region.
std::optional<SparseLmSummary> LmLoop::Accept(double quality) {
  m_.x.swap(m_.candidate);  // the residuals' pointers follow: swap them too
  for (sparse_lm::BlockSystem::Work& w : m_.work) w.at_x.swap(w.at_candidate);
  region_.x_norm =
      Eigen::Map<const Eigen::VectorXd>(m_.x.data(), static_cast<Eigen::Index>(m_.x.size())).norm();
  const auto te = Clock::now();
  int failed = -1;
  cost_ = m_.Linearize(threads_, &failed);
  summary_.evaluation_time_s += Since(te);
  if (failed >= 0) {
    summary_.failed_residual = failed;
    return Finish(Termination::kFailure,
                  "residual block " + std::to_string(failed) + " is not finite", cost_);
  }
  ++summary_.successful_steps;
  if (region_.gauss_newton) ++summary_.gauss_newton_steps;
  if (region_.gauss_newton && quality < o_.gauss_newton_min_quality) {
    region_.EndGaussNewton(o_);
  } else {
    region_.Grow(o_, quality);
  }
  region_.decrease_factor = 2.0;
  if (GradientMaxNorm() <= o_.gradient_tolerance) {
    return Finish(Termination::kConvergence, "gradient tolerance reached", cost_);
  }
  return std::nullopt;
}

// One iteration: the step, its trial point, the stopping rules, then accept or shrink.
std::optional<SparseLmSummary> LmLoop::Iterate() {
  if (summary_.iterations >= o_.max_iterations) {
    return Finish(Termination::kNoConvergence,
                  "maximum number of iterations reached: " + std::to_string(summary_.iterations),
                  cost_);
  }
  ++summary_.iterations;
  double model_change = 0.0;
  const bool valid = Step(&model_change);
  if (!valid && region_.gauss_newton) {  // e.g. H is singular without damping
    region_.EndGaussNewton(o_);
    return std::nullopt;
  }
  if (!valid) {
    if (++region_.invalid_steps >= o_.max_consecutive_invalid_steps) {
      return Finish(Termination::kFailure, "too many consecutive invalid steps", cost_);
    }
    if (region_.Shrink(o_)) {
      return Finish(Termination::kConvergence, "minimum trust region radius reached", cost_);
    }
    return std::nullopt;
  }
  region_.invalid_steps = 0;

  const auto te = Clock::now();
  double step_sq = 0.0;
  double candidate_cost = Trial(1.0, &step_sq);
  const double quality = (cost_ - candidate_cost) / model_change;
  candidate_cost = Extend(quality, candidate_cost, &step_sq);
  summary_.evaluation_time_s += Since(te);

  if (std::sqrt(step_sq) <= o_.parameter_tolerance * (region_.x_norm + o_.parameter_tolerance)) {
    return Finish(Termination::kConvergence, "parameter tolerance reached", cost_);
  }
  if (std::abs(cost_ - candidate_cost) <= o_.function_tolerance * cost_) {
    // The last step's point is kept when it is lower (Ceres keeps the point before it): its
    // cost is known already.
    if (o_.keep_last_decrease && candidate_cost < cost_) {
      m_.x.swap(m_.candidate);
      cost_ = candidate_cost;
    }
    return Finish(Termination::kConvergence, "function tolerance reached", cost_);
  }
  if (quality > o_.min_relative_decrease) return Accept(quality);
  if (region_.gauss_newton) {
    region_.EndGaussNewton(o_);
    region_.have_factor = false;  // the undamped factor preconditions the damped system poorly
  } else if (region_.Shrink(o_)) {
    return Finish(Termination::kConvergence, "minimum trust region radius reached", cost_);
  }
  return std::nullopt;
}

SparseLmSummary LmLoop::Run() {
  if (std::optional<SparseLmSummary> ended = Start()) return *ended;
  while (true) {
    if (std::optional<SparseLmSummary> ended = Iterate()) return *ended;
  }
}

}  // namespace

SparseLmSummary SparseLm::Solve(const SparseLmOptions& options) {
  SparseLmSummary summary;
  return LmLoop(*impl_, options, summary).Run();
}

}  // namespace fusemap
