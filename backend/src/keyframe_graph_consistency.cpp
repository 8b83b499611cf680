// KeyFrameGraph's noise-model checks: chi^2 per factor type, the redundancy of each type (what
// the estimated states leave of its residual dimension), the covariance scales of the lidar
// odometry and loop factors and their estimation from the residuals (variance components).
#include <Eigen/SparseCholesky>
#include <Eigen/SparseCore>
#include <algorithm>
#include <cmath>
#include <random>

#include "fusemap/backend/keyframe_graph.h"
#include "fusemap/core/error.h"
#include "scaled_covariance_cost.h"

namespace fusemap {
namespace {

bool HasCovarianceScale(FactorType type) {
  return type == FactorType::kLidar || type == FactorType::kLoop;
}

void CheckScalable(FactorType type) {
  if (!HasCovarianceScale(type)) {
    throw Error(std::string("KeyFrameGraph: ") + FactorTypeName(type) +
                " factors have no covariance scale (only lidar and loop factors do)");
  }
}

constexpr int kProbes = 32;            // Hutchinson probes for types above kExactRows rows
constexpr double kMaxStep = 100.0;     // a calibration round changes a scale by at most this
constexpr double kRegularize = 1e-10;  // of the largest diagonal entry of J^T J

}  // namespace

std::unique_ptr<ceres::CostFunction> KeyFrameGraph::WithCovarianceScale(
    FactorType type, std::unique_ptr<ceres::CostFunction> cost) {
  return std::make_unique<ScaledCovarianceCost>(std::move(cost),
                                                &covariance_scales_[static_cast<size_t>(type)]);
}

void KeyFrameGraph::SetCovarianceScale(FactorType type, double scale) {
  CheckScalable(type);
  if (!(scale > 0.0) || !std::isfinite(scale)) {
    throw ConfigError(std::string("covariance_scale.") + FactorTypeName(type),
                      "must be finite and > 0, got " + std::to_string(scale));
  }
  covariance_scales_[static_cast<size_t>(type)] = scale;
}

double KeyFrameGraph::CovarianceScale(FactorType type) const {
  return covariance_scales_[static_cast<size_t>(type)];
}

ConsistencyReport KeyFrameGraph::Consistency(bool redundancy) {
  ConsistencyReport report;
  std::vector<const Factor*> active;
  std::vector<double> r;
  for (const Factor& f : factors_) {
    if (!f.in_problem) continue;
    active.push_back(&f);
    r.assign(static_cast<size_t>(f.cost->num_residuals()), 0.0);
    if (!f.cost->Evaluate(f.blocks.data(), r.data(), nullptr)) {
      throw NumericError(FactorName(f) + ": residual could not be evaluated");
    }
    double s = 0.0;
    for (const double v : r) s += v * v;
    if (!std::isfinite(s)) throw NumericError(FactorName(f) + ": residual is not finite");
    double rho[3] = {s, 1.0, 0.0};
    if (f.loss) f.loss->Evaluate(s, rho);
    FactorTypeConsistency& c = report.by_type[FactorTypeName(f.type)];
    ++c.factors;
    c.dof += static_cast<int>(r.size());
    c.chi2 += s;
    c.robust_chi2 += rho[0];
    c.covariance_scale = covariance_scales_[static_cast<size_t>(f.type)];
  }
  if (redundancy && !active.empty()) AddRedundancy(active, report);
  return report;
}

// a_t = tr(J_t H^-1 J_t^T) = sum over columns u of J_t^T E of u^T H^-1 u, with E the identity
// (exact) or kProbes random sign columns divided by their number (Hutchinson: E[z z^T] = I).
void KeyFrameGraph::AddRedundancy(const std::vector<const Factor*>& factors,
                                  ConsistencyReport& report) {
  std::vector<double*> blocks;
  problem_->GetParameterBlocks(&blocks);
  ceres::Problem::EvaluateOptions eo;
  for (double* b : blocks) {
    if (problem_->IsParameterBlockConstant(b)) continue;
    eo.parameter_blocks.push_back(b);
    report.parameters += problem_->ParameterBlockTangentSize(b);
  }
  std::map<std::string, std::vector<int>> rows_of;  // type -> its rows of J
  int row = 0;
  for (const Factor* f : factors) {
    eo.residual_blocks.push_back(f->residual_id);
    std::vector<int>& rows = rows_of[FactorTypeName(f->type)];
    for (int n = 0; n < f->cost->num_residuals(); ++n) rows.push_back(row++);
  }
  report.redundancy_computed = true;
  report.probes = kProbes;
  if (eo.parameter_blocks.empty()) {
    for (auto& [name, c] : report.by_type) c.redundancy = c.dof;
    return;
  }
  eo.num_threads = std::max(1, config_.solver.num_threads);
  ceres::CRSMatrix crs;
  if (!problem_->Evaluate(eo, nullptr, nullptr, nullptr, &crs)) {
    throw NumericError("KeyFrameGraph: the Jacobian for the redundancy could not be evaluated");
  }
  using RowMajor = Eigen::SparseMatrix<double, Eigen::RowMajor, int>;
  const RowMajor J =
      Eigen::Map<RowMajor>(crs.num_rows, crs.num_cols, static_cast<int>(crs.values.size()),
                           crs.rows.data(), crs.cols.data(), crs.values.data());
  const Eigen::SparseMatrix<double> Jc = J;
  Eigen::SparseMatrix<double> H = Jc.transpose() * Jc;
  double max_diag = 0.0;
  for (int n = 0; n < H.cols(); ++n) max_diag = std::max(max_diag, H.coeff(n, n));
  Eigen::SparseMatrix<double> eye(H.rows(), H.cols());
  eye.setIdentity();
  H += kRegularize * std::max(max_diag, 1e-300) * eye;
  Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>> ldlt(H);
  if (ldlt.info() != Eigen::Success) {
    throw NumericError("KeyFrameGraph: J^T J could not be factored for the redundancy");
  }
  for (auto& [name, c] : report.by_type) {
    const std::vector<int>& rows = rows_of[name];
    const bool exact = static_cast<int>(rows.size()) <= ConsistencyReport::kExactRows;
    const int cols = exact ? static_cast<int>(rows.size()) : kProbes;
    std::mt19937 rng(static_cast<std::mt19937::result_type>(rows.size()));
    Eigen::MatrixXd U = Eigen::MatrixXd::Zero(crs.num_cols, cols);
    for (size_t n = 0; n < rows.size(); ++n) {
      Eigen::RowVectorXd z = Eigen::RowVectorXd::Zero(cols);
      if (exact) {
        z(static_cast<Eigen::Index>(n)) = 1.0;
      } else {
        for (int k = 0; k < cols; ++k) z(k) = (rng() & 1u) ? 1.0 : -1.0;
      }
      for (RowMajor::InnerIterator it(J, rows[n]); it; ++it) U.row(it.col()) += it.value() * z;
    }
    const Eigen::MatrixXd X = ldlt.solve(U);
    const double absorbed = (U.cwiseProduct(X)).sum() / (exact ? 1.0 : kProbes);
    if (!std::isfinite(absorbed)) {
      throw NumericError("KeyFrameGraph: the redundancy of the " + name + " factors is not finite");
    }
    c.redundancy = c.dof - absorbed;
  }
}

std::vector<CovarianceCalibrationRound> KeyFrameGraph::CalibrateCovarianceScales(
    const std::vector<FactorType>& types, int max_rounds, double tolerance, double min_redundancy) {
  for (const FactorType t : types) CheckScalable(t);
  if (max_rounds < 1) throw Error("KeyFrameGraph: calibration needs at least 1 round");
  if (!(tolerance > 0.0)) throw Error("KeyFrameGraph: calibration tolerance must be > 0");
  std::vector<CovarianceCalibrationRound> rounds;
  for (int n = 0; n < max_rounds; ++n) {
    CovarianceCalibrationRound round;
    round.before = Consistency(true);
    bool moved = false;
    for (const FactorType t : types) {
      const auto it = round.before.by_type.find(FactorTypeName(t));
      if (it == round.before.by_type.end() || it->second.redundancy < min_redundancy) continue;
      const double ratio = it->second.robust_chi2 / it->second.redundancy;
      if (!std::isfinite(ratio)) continue;
      const double step = std::clamp(ratio, 1.0 / kMaxStep, kMaxStep);
      round.scales[it->first] = CovarianceScale(t) * step;
      moved = moved || std::abs(step - 1.0) > tolerance;
    }
    if (!moved) {
      round.scales.clear();
      for (const FactorType t : types) round.scales[FactorTypeName(t)] = CovarianceScale(t);
      rounds.push_back(round);
      break;
    }
    for (const FactorType t : types) {
      const auto it = round.scales.find(FactorTypeName(t));
      if (it != round.scales.end()) SetCovarianceScale(t, it->second);
    }
    rounds.push_back(round);
    Optimize(SolveKind::kBatch);
  }
  return rounds;
}

}  // namespace fusemap
