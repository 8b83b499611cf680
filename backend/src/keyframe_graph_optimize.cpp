// KeyFrameGraph::Optimize and its steps: the window, the problem's new factors, the gauge,
// relinearization, and the solve through Ceres or fusemap's SparseLm. The graph's bookkeeping
// (adding key frames and factors, states, marginals) is keyframe_graph.cpp.
#include <ceres/solver.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <unordered_map>
#include <unordered_set>

#include "fusemap/backend/keyframe_graph.h"
#include "fusemap/backend/sparse_lm.h"
#include "fusemap/core/error.h"
#include "pose_graph_gnc.h"

namespace fusemap {

// Key frames before k0 stay as they are: factors among them only are left out, and their blocks
// in factors that reach into the window are held constant.
KeyFrameGraph::Window KeyFrameGraph::SelectWindow(SolveKind kind, int window_keyframes) {
  if (kind == SolveKind::kWindow && window_keyframes < 1) {
    throw ConfigError("window_keyframes", "a window solve needs at least 1 key frame, got " +
                                              std::to_string(window_keyframes));
  }
  Window w;
  w.k0 = kind == SolveKind::kWindow ? std::max(0, NumKeyFrames() - window_keyframes) : 0;
  // The factors a window can reach: factors_[first, end).
  w.first =
      static_cast<size_t>(std::lower_bound(reach_.begin(), reach_.end(), w.k0) - reach_.begin());
  if (w.k0 > 0) {
    std::unordered_set<const double*> seen;
    for (size_t i = w.first; i < factors_.size(); ++i) {
      const Factor& f = factors_[i];
      if (!w.Reaches(f)) continue;
      for (int k : f.keyframes) {
        if (k >= w.k0) continue;
        StateBlocks& s = states_[static_cast<size_t>(k)];
        for (double* b : {s.pose, s.speed_bias, s.gnss_error, s.lidar_jitter}) {
          if (seen.insert(b).second) w.held.push_back(b);
        }
      }
    }
  }
  w.held_set.insert(w.held.begin(), w.held.end());
  return w;
}

bool KeyFrameGraph::Window::Reaches(const Factor& f) const {
  return std::any_of(f.keyframes.begin(), f.keyframes.end(), [this](int k) { return k >= k0; });
}

bool KeyFrameGraph::Window::Active(const Factor& f) const {
  return f.in_problem && (k0 == 0 || Reaches(f));
}

// New active factors enter the problem; their new blocks get the manifold (poses) or, with the
// IMU off, are held constant (speed-bias).
void KeyFrameGraph::OfferNewFactors() {
  for (; factors_offered_ < factors_.size(); ++factors_offered_) {
    Factor& f = factors_[factors_offered_];
    if (f.in_problem || !config_.use.Enabled(f.type) || (f.needs_imu && !config_.use.imu)) continue;
    for (size_t n = 0; n < f.blocks.size(); ++n) {
      double* b = f.blocks[n];
      if (problem_->HasParameterBlock(b)) continue;
      if (b == &wheel_scale_) {
        problem_->AddParameterBlock(b, 1);
      } else if (f.vector_size[n] > 0) {
        problem_->AddParameterBlock(b, f.vector_size[n]);
      } else if (f.is_speed_bias[n]) {
        problem_->AddParameterBlock(b, 9);
        if (!config_.use.imu) problem_->SetParameterBlockConstant(b);
      } else {
        problem_->AddParameterBlock(b, 7, const_cast<PoseManifold*>(&manifold_));
      }
    }
    f.residual_id = problem_->AddResidualBlock(f.cost.get(), f.loss.get(), f.blocks);
    f.in_problem = true;
  }
}

// Gauge: a prior, or GNSS fixes at three or more key frames, fix it; otherwise hold the first
// pose (a window's held blocks fix it too).
void KeyFrameGraph::UpdateGauge(const Window& w, SolveReport& report) {
  int active_priors = 0, active_gnss = 0;
  for (size_t i = w.first; i < factors_.size(); ++i) {
    const Factor& f = factors_[i];
    if (!w.Active(f)) continue;
    if (f.type == FactorType::kPrior) ++active_priors;
    if (f.type == FactorType::kGnss) ++active_gnss;  // the fixes, not their error state
  }
  double* first_pose = states_.front().pose;
  const bool need_gauge = active_priors == 0 && active_gnss < 3 && w.held.empty();
  if (problem_->HasParameterBlock(first_pose)) {
    if (need_gauge && !gauge_held_) {
      problem_->SetParameterBlockConstant(first_pose);
      gauge_held_ = true;
    } else if (!need_gauge && gauge_held_) {
      problem_->SetParameterBlockVariable(first_pose);
      gauge_held_ = false;
    }
  }
  if (gauge_held_)
    report.notes.push_back("no prior and no GNSS: gauge fixed by holding key frame 0 constant");
}

// Only factors that reach into the window can see their states change, so a window solve's
// preparation costs O(window), not O(graph).
void KeyFrameGraph::RelinearizeWindow(const Window& w, SolveReport& report) {
  for (size_t i = w.first; i < factors_.size(); ++i) {
    const Factor& f = factors_[i];
    if (!w.Active(f) || !f.relinearize) continue;
    if (!f.relinearize(f.blocks[1], f.blocks.size() == 4 ? f.blocks[3] : nullptr)) continue;
    if (f.type == FactorType::kImu) ++report.relinearized_imu_factors;
    if (f.type == FactorType::kWheel) ++report.relinearized_wheel_factors;
  }
}

SolveReport KeyFrameGraph::Optimize(SolveKind kind, int window_keyframes) {
  const auto t0 = std::chrono::steady_clock::now();
  SolveReport report;
  report.index = static_cast<int>(reports_.size()) + 1;
  report.kind = kind == SolveKind::kBatch    ? "batch"
                : kind == SolveKind::kWindow ? "window"
                                             : "incremental";
  const Window w = SelectWindow(kind, window_keyframes);
  OfferNewFactors();
  for (size_t i = w.first; i < factors_.size(); ++i) {
    const Factor& f = factors_[i];
    if (!w.Active(f)) continue;
    ++report.edges_by_type[FactorTypeName(f.type)];
    ++report.edges;
  }
  for (size_t k = static_cast<size_t>(w.k0); k < states_.size(); ++k) {
    if (problem_->HasParameterBlock(states_[k].pose)) ++report.vertices;
  }
  if (report.edges == 0) {
    report.converged = true;
    report.termination = "no active factors";
  } else {
    UpdateGauge(w, report);
    RelinearizeWindow(w, report);
    if (config_.loop_loss == RobustLoss::kGnc) {
      SolveWithLoopGnc(kind, w, report);
    } else {
      SolveOnce(kind, w, report);
    }
  }
  report.time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  keyframes_at_last_solve_ = NumKeyFrames();
  reports_.push_back(report);
  return report;
}

void KeyFrameGraph::SolveOnce(SolveKind kind, const Window& w, SolveReport& report) {
  if (config_.solver.solver == "ceres") {
    SolveWithCeres(w, report);
  } else {
    SolveWithSparseLm(kind, w, report);
  }
}

// GNC over the loop factors (pose_graph_gnc.h): the rounds' solves stop after 10 iterations (the
// weights change after each), the last runs to convergence; the report sums the rounds.
void KeyFrameGraph::SolveWithLoopGnc(SolveKind kind, const Window& w, SolveReport& report) {
  std::vector<size_t> loops;
  for (size_t i = 0; i < factors_.size(); ++i) {
    if (factors_[i].type == FactorType::kLoop && factors_[i].in_problem) loops.push_back(i);
  }
  gnc::Problem p;
  p.gated.assign(loops.size(), 1);
  p.residuals = [&](std::vector<gnc::Residual>& r) {
    r.resize(loops.size());
    for (size_t k = 0; k < loops.size(); ++k) {
      const Factor& f = factors_[loops[k]];
      f.cost->Evaluate(f.blocks.data(), r[k].data(), nullptr);
    }
  };
  const SolverSettings settings = config_.solver;
  SolveReport total = report;
  bool first = true;
  p.solve = [&](const std::vector<double>& weights, bool final_round) {
    for (size_t k = 0; k < loops.size(); ++k)
      static_cast<gnc::WeightLoss*>(factors_[loops[k]].loss.get())->weight = weights[k];
    if (!final_round) config_.solver.max_iterations = std::min(settings.max_iterations, 10);
    SolveReport r = report;
    SolveOnce(kind, w, r);
    config_.solver = settings;
    if (first) total.cost_before = r.cost_before;
    first = false;
    total.iterations += r.iterations;
    total.cost_after = r.cost_after;
    total.converged = r.converged;
    total.termination = r.termination;
    total.linear_solver = r.linear_solver;
    total.linear_solver_time_s += r.linear_solver_time_s;
    total.evaluation_time_s += r.evaluation_time_s;
    return r.iterations;
  };
  gnc::Options o;
  o.scale = gnc::Options::Scale::kStated;
  std::vector<double> weights;
  const gnc::Result g = gnc::Run(p, o, weights);
  report = total;
  report.converged = report.converged && g.converged;
  report.notes.push_back("loop GNC: " + std::to_string(g.rounds) + " rounds, " +
                         std::to_string(g.rejected) + " of " + std::to_string(loops.size()) +
                         " loop factors dropped");
}

// The window through Ceres: every factor stays in the problem, every old block is held.
void KeyFrameGraph::SolveWithCeres(const Window& w, SolveReport& report) {
  // Ceres reports a non-finite start only as a failed solve; name the factor first.
  for (const Factor& f : factors_) {
    if (f.in_problem) CheckFinite(f);
  }
  std::vector<double*> made_constant;
  for (size_t k = 0; k < static_cast<size_t>(w.k0); ++k) {
    for (double* b :
         {states_[k].pose, states_[k].speed_bias, states_[k].gnss_error, states_[k].lidar_jitter}) {
      if (problem_->HasParameterBlock(b) && !problem_->IsParameterBlockConstant(b)) {
        problem_->SetParameterBlockConstant(b);
        made_constant.push_back(b);
      }
    }
  }
  ceres::Solver::Summary summary;
  ceres::Solve(MakeSolverOptions(config_.solver), problem_.get(), &summary);
  for (double* b : made_constant) problem_->SetParameterBlockVariable(b);
  if (summary.termination_type == ceres::FAILURE || !std::isfinite(summary.final_cost)) {
    for (const Factor& f : factors_) {
      if (f.in_problem) CheckFinite(f);
    }
    throw NumericError("key-frame graph solve failed: " + summary.message);
  }
  report.iterations = static_cast<int>(summary.iterations.size()) - 1;
  report.cost_before = summary.initial_cost;
  report.cost_after = summary.final_cost;
  report.converged = summary.termination_type == ceres::CONVERGENCE;
  report.termination = summary.message;
  report.linear_solver_time_s = summary.linear_solver_time_in_seconds;
  report.linear_solver = "ceres";
  report.evaluation_time_s =
      summary.residual_evaluation_time_in_seconds + summary.jacobian_evaluation_time_in_seconds;
}

// The same problem for fusemap's own solver: the same blocks, manifolds, constant blocks, cost
// functions and losses, restricted to the window's factors.
void KeyFrameGraph::SolveWithSparseLm(SolveKind kind, const Window& w, SolveReport& report) {
  SparseLm lm;
  std::unordered_map<const double*, int> block_index;
  std::vector<const Factor*> in_solver;
  std::vector<int> ids;
  const double* first_pose = states_.front().pose;
  for (size_t i = w.first; i < factors_.size(); ++i) {
    const Factor& f = factors_[i];
    if (!w.Active(f)) continue;
    ids.clear();
    for (size_t n = 0; n < f.blocks.size(); ++n) {
      double* b = f.blocks[n];
      auto [it, inserted] = block_index.emplace(b, 0);
      if (inserted) {
        if (b == &wheel_scale_) {
          it->second = lm.AddParameterBlock(b, 1);
        } else if (f.vector_size[n] > 0) {
          it->second = lm.AddParameterBlock(b, f.vector_size[n]);
          if (w.held_set.count(b)) lm.SetParameterBlockConstant(it->second);
        } else if (f.is_speed_bias[n]) {
          it->second = lm.AddParameterBlock(b, 9);
          if (!config_.use.imu || w.held_set.count(b)) lm.SetParameterBlockConstant(it->second);
        } else {
          it->second = lm.AddParameterBlock(b, 7, &manifold_);
          if ((gauge_held_ && b == first_pose) || w.held_set.count(b))
            lm.SetParameterBlockConstant(it->second);
        }
      }
      ids.push_back(it->second);
    }
    lm.AddResidualBlock(f.cost.get(), f.loss.get(), ids);
    in_solver.push_back(&f);
  }
  SparseLmOptions lm_options = MakeSparseLmOptions(config_.solver);
  // Whole-graph solves of long drives take many small steps in their tail: conjugate gradients
  // on the previous factorization then stand in for most refactorizations (as in the pose-graph
  // benchmarks). Window solves are small enough to factor anew.
  lm_options.reuse_factorization = kind != SolveKind::kWindow;
  const SparseLmSummary summary = lm.Solve(lm_options);
  if (summary.failed_residual >= 0) {
    throw NumericError(FactorName(*in_solver[static_cast<size_t>(summary.failed_residual)]) +
                       ": residual is not finite");
  }
  if (summary.termination == SparseLmSummary::Termination::kFailure ||
      !std::isfinite(summary.final_cost)) {
    throw NumericError("key-frame graph solve failed: " + summary.message);
  }
  report.iterations = summary.iterations;
  report.cost_before = summary.initial_cost;
  report.cost_after = summary.final_cost;
  report.converged = summary.termination == SparseLmSummary::Termination::kConvergence;
  report.termination = summary.message;
  report.linear_solver_time_s = summary.linear_solver_time_s;
  report.linear_solver = summary.linear_solver;
  report.evaluation_time_s = summary.evaluation_time_s;
}

}  // namespace fusemap
