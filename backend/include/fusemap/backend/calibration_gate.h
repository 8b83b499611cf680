// The calibration's gate: which factors of one type a variance-component step counts.
#pragma once

#include <Eigen/Core>
#include <vector>

namespace fusemap::calibration_gate {

/// Quantile of chi^2(m) at the standard normal quantile z (Wilson-Hilferty); m need not be an
/// integer.
double Chi2Quantile(double m, double z);

/// Satterthwaite's effective number of degrees of freedom of the chi^2 of residuals whose
/// second moment is S = mean(r r^T): with S's eigenvalues l_i the chi^2 is sum_i l_i z_i^2,
/// close in distribution to c chi^2(m) for m = (sum l)^2 / sum l^2 = tr(S)^2 / |S|_F^2, which
/// lies in [1, dim]. Every residual has the same dimension; none gives 0.
double EffectiveDimension(const std::vector<const Eigen::VectorXd*>& residuals);

/// Which residuals (whitened, one per factor of a type) are within the gate: chi^2 at most the
/// 99.9 % quantile of chi^2(m) times the type's median chi^2 over the median of chi^2(m). The
/// gate follows the scale the residuals show, so a scale far off does not make every factor an
/// outlier. m is each residual's dimension; with `effective`, when at least 10 m factors of that
/// dimension are at or below the type's median (the bulk, which no outlier reaches), m becomes
/// their effective dimension (above) and the gate is drawn again: a residual that the vehicle's or
/// the states' loose directions leave nearly one-dimensional has a longer tail than chi^2 of its
/// row count, and a gate drawn for the rows would cut into it and bias the scale low. The bulk
/// alone sets the shape, so a heavy tail in a few directions does not widen the gate for itself
/// (cutting at the median draws an anisotropic shape towards the isotropic one, never away).
std::vector<char> Within(const std::vector<Eigen::VectorXd>& residuals, bool effective = true);

}  // namespace fusemap::calibration_gate
