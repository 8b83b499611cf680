#include "fusemap/backend/solver_options.h"

#include <string>

#include "fusemap/core/error.h"

namespace fusemap {

void SolverSettings::Validate(const char* prefix) const {
  const std::string p(prefix);
  if (max_iterations < 1)
    throw ConfigError(p + ".max_iterations", "must be >= 1, got " + std::to_string(max_iterations));
  if (num_threads < 1)
    throw ConfigError(p + ".num_threads", "must be >= 1, got " + std::to_string(num_threads));
  if (!(function_tolerance > 0.0)) throw ConfigError(p + ".function_tolerance", "must be > 0");
  if (!(gradient_tolerance > 0.0)) throw ConfigError(p + ".gradient_tolerance", "must be > 0");
  if (!(parameter_tolerance > 0.0)) throw ConfigError(p + ".parameter_tolerance", "must be > 0");
  if (sparse_library != "suite_sparse" && sparse_library != "eigen_sparse" &&
      sparse_library != "auto") {
    throw ConfigError(p + ".sparse_library",
                      "must be suite_sparse, eigen_sparse or auto, got '" + sparse_library + "'");
  }
  if (solver != "fusemap" && solver != "ceres") {
    throw ConfigError(p + ".solver", "must be fusemap or ceres, got '" + solver + "'");
  }
}

ceres::Solver::Options MakeSolverOptions(const SolverSettings& settings) {
  ceres::Solver::Options options;
  options.minimizer_type = ceres::TRUST_REGION;
  options.trust_region_strategy_type = ceres::LEVENBERG_MARQUARDT;
  options.linear_solver_type = ceres::SPARSE_NORMAL_CHOLESKY;
  options.sparse_linear_algebra_library_type =
      settings.sparse_library == "eigen_sparse" ? ceres::EIGEN_SPARSE : ceres::SUITE_SPARSE;
  options.num_threads = settings.num_threads;
  options.max_num_iterations = settings.max_iterations;
  options.function_tolerance = settings.function_tolerance;
  options.gradient_tolerance = settings.gradient_tolerance;
  options.parameter_tolerance = settings.parameter_tolerance;
  options.minimizer_progress_to_stdout = false;
  options.logging_type = ceres::SILENT;
  return options;
}

SparseLmOptions MakeSparseLmOptions(const SolverSettings& settings) {
  SparseLmOptions options;
  options.max_iterations = settings.max_iterations;
  options.num_threads = settings.num_threads;
  options.function_tolerance = settings.function_tolerance;
  options.gradient_tolerance = settings.gradient_tolerance;
  options.parameter_tolerance = settings.parameter_tolerance;
  options.gauss_newton_first = true;
  if (settings.sparse_library == "eigen_sparse") {
    options.factorization = SparseFactorization::kEigenSimplicial;
  } else if (settings.sparse_library == "auto") {
    options.factorization = SparseFactorization::kByFill;
  } else {
    options.factorization = SparseFactorization::kCholmodAuto;
  }
  return options;
}

}  // namespace fusemap
