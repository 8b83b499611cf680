// KeyFrameGraph's noise-model checks: chi^2 per factor type, the redundancy of each type (what
// the estimated states leave of its residual dimension), the covariance scales of the lidar
// odometry, loop, IMU and wheel factors and their estimation from the residuals (variance
// components).
#include <Eigen/Eigenvalues>
#include <algorithm>
#include <array>
#include <cmath>
#include <set>
#include <utility>

#include "fusemap/backend/absorbed_dimensions.h"
#include "fusemap/backend/calibration_gate.h"
#include "fusemap/backend/calibration_rounds.h"
#include "fusemap/backend/keyframe_graph.h"
#include "fusemap/backend/wheel_noise_split.h"
#include "fusemap/core/error.h"
#include "fusemap/factors/odometer_factor.h"
#include "scaled_covariance_cost.h"

namespace fusemap {
namespace {

bool HasCovarianceScale(FactorType type) { return type != FactorType::kPrior; }

void CheckScalable(FactorType type) {
  if (!HasCovarianceScale(type)) {
    throw Error(std::string("KeyFrameGraph: ") + FactorTypeName(type) +
                " factors have no covariance scale (every type but the prior has one)");
  }
}

constexpr int kProbes = 32;            // Hutchinson probes for types above kExactRows rows
constexpr double kMaxStep = 100.0;     // a calibration round changes a scale by at most this
constexpr double kRegularize = 1e-10;  // of the largest diagonal entry of J_f^T J_f

/// dof - absorbed, with what is within the rounding of the trace (1e-9 per dimension) of 0 taken
/// as 0: a prior that only holds the gauge absorbs all of its dimension, and a remainder of
/// 1e-15 would read as a chi^2 / redundancy of 1e7.
double Redundancy(int dof, double absorbed) {
  const double r = dof - absorbed;
  return std::abs(r) <= 1e-9 * dof ? 0.0 : r;
}

}  // namespace

std::unique_ptr<ceres::CostFunction> KeyFrameGraph::WithCovarianceScale(
    FactorType type, std::unique_ptr<ceres::CostFunction> cost) {
  const double* axes = type == FactorType::kLidar ? lidar_axis_scales_.data() : nullptr;
  return std::make_unique<ScaledCovarianceCost>(
      std::move(cost), &covariance_scales_[static_cast<size_t>(type)], axes);
}

void KeyFrameGraph::SetLidarAxisScales(const std::array<double, 6>& scales) {
  for (size_t i = 0; i < scales.size(); ++i) {
    if (!(scales[i] > 0.0) || !std::isfinite(scales[i])) {
      throw ConfigError("lidar_axis_scales[" + std::to_string(i) + "]",
                        "must be finite and > 0, got " + std::to_string(scales[i]));
    }
  }
  lidar_axis_scales_ = scales;
}

namespace {

// The encoder + gyro factor behind a wheel factor's covariance scale, or null (a standstill
// factor, a cost of a test's own).
OdometerFactor* OdometerOf(ceres::CostFunction& cost) {
  auto* scaled = dynamic_cast<ScaledCovarianceCost*>(&cost);
  return scaled != nullptr ? dynamic_cast<OdometerFactor*>(&scaled->mutable_inner()) : nullptr;
}
const OdometerFactor* OdometerOf(const ceres::CostFunction& cost) {
  const auto* scaled = dynamic_cast<const ScaledCovarianceCost*>(&cost);
  return scaled != nullptr ? dynamic_cast<const OdometerFactor*>(&scaled->inner()) : nullptr;
}

}  // namespace

void KeyFrameGraph::SetWheelNoiseScales(const std::array<double, 3>& scales) {
  for (size_t i = 0; i < scales.size(); ++i) {
    if (!(scales[i] > 0.0) || !std::isfinite(scales[i])) {
      throw ConfigError(std::string("wheel_noise_scales.") + kWheelNoiseParts[i],
                        "must be finite and > 0, got " + std::to_string(scales[i]));
    }
  }
  for (Factor& f : factors_) {
    if (f.type != FactorType::kWheel) continue;
    if (OdometerFactor* odometer = OdometerOf(*f.cost)) odometer->SetEncoderNoiseScales(scales);
  }
  wheel_noise_scales_ = scales;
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

namespace {

/// A wheel factor's chi^2 per noise source (wheel_noise_split.h); other factors add nothing.
void AddNoiseParts(const ceres::CostFunction& cost, double const* const* blocks, double scale,
                   FactorTypeConsistency* c) {
  const OdometerFactor* odometer = OdometerOf(cost);
  if (odometer == nullptr) return;
  for (const auto& [name, part] : WheelNoiseSplit(*odometer, blocks, scale)) {
    c->noise_parts[name].first += part.chi2;
    c->noise_parts[name].second += part.share;
  }
}

}  // namespace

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
    if (f.type == FactorType::kWheel) {
      AddNoiseParts(*f.cost, f.blocks.data(), c.covariance_scale, &c);
    }
  }
  if (!redundancy || active.empty()) return report;
  std::vector<std::string> group;
  for (const Factor* f : active) group.emplace_back(FactorTypeName(f->type));
  const std::map<std::string, double> absorbed =
      AbsorbedDimensions(active, group, /*apply_loss=*/true, &report.parameters);
  for (auto& [name, c] : report.by_type) c.redundancy = Redundancy(c.dof, absorbed.at(name));
  std::set<FactorType> types;
  for (const Factor* f : active) types.insert(f->type);
  for (const FactorType t : types) {
    const CalibrationStep step = StepFor({t});
    FactorTypeConsistency& c = report.by_type[FactorTypeName(t)];
    c.gated_chi2 = step.chi2;
    c.gated_redundancy = step.redundancy;
    c.outside_gate = step.outliers;
  }
  report.redundancy_computed = true;
  report.probes = kProbes;
  return report;
}

// a_g = tr(J_g H^-1 J_g^T) with the blocks the priors touch held apart (absorbed_dimensions.h):
// without IMU or GNSS the start-pose prior is all that holds the gauge, and a loose one leaves
// J^T J nearly singular.
std::map<std::string, double> KeyFrameGraph::AbsorbedDimensions(
    const std::vector<const Factor*>& factors, const std::vector<std::string>& group,
    bool apply_loss, int* parameters, const std::vector<WeightedRows>* weighted) {
  // The columns in the order the factors first use the blocks: Problem::GetParameterBlocks
  // follows the blocks' addresses, which differ from run to run, and with them the
  // factorization's rounding.
  ceres::Problem::EvaluateOptions eo;
  eo.apply_loss_function = apply_loss;
  *parameters = 0;
  std::set<const double*> seen, prior_blocks;
  for (const Factor* f : factors) {
    if (f->type == FactorType::kPrior) prior_blocks.insert(f->blocks.begin(), f->blocks.end());
  }
  std::vector<bool> held;
  for (const Factor* f : factors) {
    for (double* b : f->blocks) {
      if (!seen.insert(b).second || problem_->IsParameterBlockConstant(b)) continue;
      eo.parameter_blocks.push_back(b);
      const int size = problem_->ParameterBlockTangentSize(b);
      *parameters += size;
      held.insert(held.end(), static_cast<size_t>(size), prior_blocks.count(b) > 0);
    }
  }
  std::map<std::string, std::vector<RowCombination>> rows_of;  // group -> its rows of J
  int row = 0;
  for (size_t i = 0; i < factors.size(); ++i) {
    eo.residual_blocks.push_back(factors[i]->residual_id);
    const std::string& g = group[i];
    const bool by_row = !g.empty() && g.back() == '#';
    std::vector<RowCombination>* rows = g.empty() || by_row ? nullptr : &rows_of[g];
    const int first = row;
    for (int n = 0; n < factors[i]->cost->num_residuals(); ++n, ++row) {
      if (rows) rows->push_back({{row, 1.0}});
      if (by_row) rows_of[g + std::to_string(n)].push_back({{row, 1.0}});
    }
    if (weighted == nullptr) continue;
    for (const auto& [name, B] : (*weighted)[i]) {
      std::vector<RowCombination>& of = rows_of[name];
      for (Eigen::Index c = 0; c < B.cols(); ++c) {
        RowCombination combination;
        for (Eigen::Index n = 0; n < B.rows(); ++n) {
          if (B(n, c) != 0.0) combination.emplace_back(first + static_cast<int>(n), B(n, c));
        }
        of.push_back(std::move(combination));
      }
    }
  }
  if (eo.parameter_blocks.empty()) {
    std::map<std::string, double> absorbed;
    for (const auto& [name, rows] : rows_of) absorbed[name] = 0.0;
    return absorbed;
  }
  eo.num_threads = std::max(1, config_.solver.num_threads);
  ceres::CRSMatrix crs;
  if (!problem_->Evaluate(eo, nullptr, nullptr, nullptr, &crs)) {
    throw NumericError("KeyFrameGraph: the Jacobian for the redundancy could not be evaluated");
  }
  const RowMajorSparse J =
      Eigen::Map<RowMajorSparse>(crs.num_rows, crs.num_cols, static_cast<int>(crs.values.size()),
                                 crs.rows.data(), crs.cols.data(), crs.values.data());
  AbsorbedOptions options;
  options.exact_rows = ConsistencyReport::kExactRows;
  options.probes = kProbes;
  options.regularize = kRegularize;
  return fusemap::AbsorbedDimensions(J, rows_of, held, options);
}

// One variance-component step for `types`: chi^2 (no robust loss) over the factors within the
// gate (calibration_gate.h), over the redundancy of those factors without the loss's weights. A
// robust loss caps each factor's robust chi^2 whatever its scale (Cauchy: log(1 + s)), so the
// robust figures cannot tell the scale; the gate keeps the outliers out instead. With several
// types, each keeps its own gate and the figures are summed over them.
KeyFrameGraph::CalibrationStep KeyFrameGraph::StepFor(const std::vector<FactorType>& types,
                                                      std::array<CalibrationStep, 6>* axes,
                                                      std::array<CalibrationStep, 3>* parts) {
  std::vector<const Factor*> active;
  std::vector<std::pair<int, int>> slot;  // per active factor: (type, residual), -1 for others
  std::vector<std::vector<Eigen::VectorXd>> residuals(types.size());  // per type
  for (const Factor& f : factors_) {
    if (!f.in_problem) continue;
    active.push_back(&f);
    slot.emplace_back(-1, -1);
    const auto it = std::find(types.begin(), types.end(), f.type);
    if (it == types.end()) continue;
    Eigen::VectorXd r = Eigen::VectorXd::Zero(f.cost->num_residuals());
    if (!f.cost->Evaluate(f.blocks.data(), r.data(), nullptr)) {
      throw NumericError(FactorName(f) + ": residual could not be evaluated");
    }
    std::vector<Eigen::VectorXd>& of_type = residuals[static_cast<size_t>(it - types.begin())];
    slot.back() = {static_cast<int>(it - types.begin()), static_cast<int>(of_type.size())};
    of_type.push_back(std::move(r));
  }
  std::vector<std::vector<char>> within(types.size());
  for (size_t t = 0; t < types.size(); ++t)
    within[t] = calibration_gate::Within(residuals[t], config_.gate_effective_dimension);
  CalibrationStep step;
  std::vector<std::string> group(active.size());
  std::vector<WeightedRows> weighted(parts != nullptr ? active.size() : 0);
  if (axes != nullptr) *axes = {};
  if (parts != nullptr) *parts = {};
  for (size_t i = 0; i < active.size(); ++i) {
    const auto [t, k] = slot[i];
    if (t < 0) continue;
    if (!within[static_cast<size_t>(t)][static_cast<size_t>(k)]) {
      ++step.outliers;
      continue;
    }
    const Eigen::VectorXd& r = residuals[static_cast<size_t>(t)][static_cast<size_t>(k)];
    const bool by_axis = axes != nullptr && active[i]->type == FactorType::kLidar;
    group[i] = by_axis ? "in#" : "in";
    step.chi2 += r.squaredNorm();
    step.dof += static_cast<int>(r.size());
    for (int n = 0; by_axis && n < static_cast<int>(r.size()) && n < 6; ++n) {
      (*axes)[static_cast<size_t>(n)].chi2 += r[n] * r[n];
      ++(*axes)[static_cast<size_t>(n)].dof;
    }
    if (parts != nullptr && active[i]->type == FactorType::kWheel) {
      AddWheelParts(*active[i], parts, &weighted[i]);
    }
  }
  if (step.dof == 0) return step;
  int parameters = 0;
  std::map<std::string, double> absorbed =
      AbsorbedDimensions(active, group, false, &parameters, parts != nullptr ? &weighted : nullptr);
  double total = absorbed["in"];
  for (int n = 0; axes != nullptr && n < 6; ++n) {
    CalibrationStep& a = (*axes)[static_cast<size_t>(n)];
    const double an = absorbed["in#" + std::to_string(n)];
    a.redundancy = Redundancy(a.dof, an);
    total += an;
  }
  step.redundancy = Redundancy(step.dof, total);
  // Each part's redundancy: its share of the dimension, tr(L P_k L^T), less what the states
  // absorb of it.
  for (size_t n = 0; parts != nullptr && n < parts->size(); ++n) {
    (*parts)[n].redundancy -= absorbed[std::string("part:") + kWheelNoiseParts[n]];
  }
  return step;
}

// A wheel factor's chi^2 and dimension split by encoder density (wheel_noise_split.h) added to
// *parts (the share's trace in `redundancy`, until StepFor takes the absorbed part off), and its
// rows' weights for each part, B with B B^T = L P_k L^T, for the part's absorbed dimension.
void KeyFrameGraph::AddWheelParts(const Factor& f, std::array<CalibrationStep, 3>* parts,
                                  WeightedRows* weighted) const {
  const OdometerFactor* odometer = OdometerOf(*f.cost);
  if (odometer == nullptr) return;  // a standstill factor: the type's figures only
  const std::map<std::string, WheelNoisePart> split =
      WheelNoiseSplit(*odometer, f.blocks.data(), covariance_scales_[static_cast<size_t>(f.type)]);
  for (size_t n = 0; n < kWheelNoiseParts.size(); ++n) {
    const WheelNoisePart& part = split.at(kWheelNoiseParts[n]);
    CalibrationStep& p = (*parts)[n];
    p.chi2 += part.chi2;
    p.redundancy += part.share;
    // The symmetric square root, with the rounding's negative eigenvalues (the parts are
    // differences of covariances) taken as 0.
    const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(
        0.5 * (part.whitened + part.whitened.transpose()));
    const Eigen::VectorXd root = es.eigenvalues().cwiseMax(0.0).cwiseSqrt();
    weighted->emplace_back(std::string("part:") + kWheelNoiseParts[n],
                           es.eigenvectors() * root.asDiagonal());
  }
}

std::vector<CovarianceCalibrationRound> KeyFrameGraph::CalibrateCovarianceScales(
    const std::vector<FactorType>& types, int max_rounds, double tolerance, double min_redundancy,
    double min_fraction) {
  for (const FactorType t : types) CheckScalable(t);
  if (max_rounds < 1) throw Error("KeyFrameGraph: calibration needs at least 1 round");
  if (!(tolerance > 0.0)) throw Error("KeyFrameGraph: calibration tolerance must be > 0");
  std::vector<CovarianceCalibrationRound> rounds;
  RunCalibrationRounds(
      max_rounds,
      [&](int) {
        CovarianceCalibrationRound round;
        std::map<FactorType, double> next;
        bool moved = false;
        std::vector<FactorType> alone_too_little;  // lidar or loop below the redundancy floor
        std::array<double, 6> next_axes = lidar_axis_scales_;
        std::array<double, 3> next_wheel = wheel_noise_scales_;
        const auto apply = [&](const std::vector<FactorType>& group, const std::string& name,
                               const CalibrationStep& step) {
          const double ratio = step.chi2 / step.redundancy;
          round.chi2_per_redundancy[name] = ratio;
          if (!std::isfinite(ratio)) return;
          const double change = std::clamp(ratio, 1.0 / kMaxStep, kMaxStep);
          for (const FactorType t : group) next[t] = CovarianceScale(t) * change;
          moved = moved || MovedBy(1.0, change, tolerance);
        };
        // A type that passed the floors, split into parts (the lidar's body axes, the encoder's
        // densities), each scaled on its own by its chi^2 over its redundancy. A part needs only
        // enough rows left to tell its scale (a quarter of them would keep a part stated far too
        // tight from ever being corrected: the tighter it is told, the more of its rows the
        // states absorb). A part in `kept` is reported and keeps its scale.
        const auto apply_parts = [&](const std::string& name, const CalibrationStep& step,
                                     const auto& parts, const auto& part_names, const auto& kept,
                                     auto* scales) {
          round.chi2_per_redundancy[name] = step.chi2 / step.redundancy;
          for (size_t n = 0; n < parts.size(); ++n) {
            const double ratio = parts[n].chi2 / parts[n].redundancy;
            if (!(parts[n].redundancy >= min_redundancy) || !std::isfinite(ratio)) continue;
            round.chi2_per_redundancy[name + ":" + part_names[n]] = ratio;
            if (kept[n]) continue;
            const double change = std::clamp(ratio, 1.0 / kMaxStep, kMaxStep);
            (*scales)[n] *= change;
            moved = moved || MovedBy(1.0, change, tolerance);
          }
        };
        const auto enough = [&](const CalibrationStep& step) {
          return step.redundancy >= min_redundancy && step.redundancy >= min_fraction * step.dof;
        };
        for (const FactorType t : types) {
          const bool by_axis = t == FactorType::kLidar && config_.calibrate_lidar_axes;
          const bool by_part = t == FactorType::kWheel && config_.calibrate_wheel_noise;
          std::array<CalibrationStep, 6> axes;
          std::array<CalibrationStep, 3> parts;
          const CalibrationStep step =
              StepFor({t}, by_axis ? &axes : nullptr, by_part ? &parts : nullptr);
          const std::string name = FactorTypeName(t);
          round.outliers[name] = step.outliers;
          if (!enough(step)) {
            if (t == FactorType::kLidar || t == FactorType::kLoop) alone_too_little.push_back(t);
            continue;
          }
          if (by_axis) {
            apply_parts(name, step, axes, kLidarAxisNames, std::array<bool, 6>{}, &next_axes);
          } else if (by_part) {
            // The gyro's part stays (it is the IMU's); a density the log states stays too.
            apply_parts(name, step, parts, kWheelNoiseParts, config_.wheel_noise_stated,
                        &next_wheel);
          } else {
            apply({t}, name, step);
          }
        }
        // Lidar odometry and loops share one registration covariance (the configured scale
        // times the inverse information). With loops as their only redundancy neither can be
        // told apart from the other, but the loops' misclosures do tell the scale of the two
        // together. Left at the configured one, a path whose loops close far tighter than
        // stated claims slack at low frequency, which an absolute factor (GNSS) then fills.
        if (alone_too_little.size() == 2) {
          const CalibrationStep joint = StepFor(alone_too_little);
          if (joint.redundancy >= min_redundancy) apply(alone_too_little, kJointLidarLoop, joint);
        }
        if (moved) {
          for (const auto& [t, scale] : next) SetCovarianceScale(t, scale);
          SetLidarAxisScales(next_axes);
          if (next_wheel != wheel_noise_scales_) SetWheelNoiseScales(next_wheel);
        }
        for (const FactorType t : types) round.scales[FactorTypeName(t)] = CovarianceScale(t);
        const auto record_parts = [&](FactorType t, const auto& part_names, const auto& scales) {
          for (size_t n = 0; n < scales.size(); ++n) {
            round.scales[std::string(FactorTypeName(t)) + ":" + part_names[n]] = scales[n];
          }
        };
        if (config_.calibrate_lidar_axes) {
          record_parts(FactorType::kLidar, kLidarAxisNames, lidar_axis_scales_);
        }
        const bool wheel_calibrated =
            std::find(types.begin(), types.end(), FactorType::kWheel) != types.end();
        if (config_.calibrate_wheel_noise && wheel_calibrated) {
          record_parts(FactorType::kWheel, kWheelNoiseParts, wheel_noise_scales_);
        }
        rounds.push_back(round);
        return moved ? RoundOutcome::kApplied : RoundOutcome::kSettled;
      },
      [&] { Optimize(SolveKind::kBatch); });
  return rounds;
}

}  // namespace fusemap
