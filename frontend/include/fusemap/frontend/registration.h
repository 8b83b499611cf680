// Point-to-plane ICP of a point set against a VoxelPlaneMap: Gauss-Newton on SE(3) with a
// Geman-McClure kernel, correspondences by nanoflann, linear system summed on all cores (TBB).
#pragma once

#include <Eigen/Core>
#include <vector>

#include "fusemap/core/se3.h"
#include "fusemap/frontend/voxel_plane_map.h"

namespace fusemap::frontend {

struct RegistrationOptions {
  int max_iterations = 50;
  /// Stop when the update is below both [rad] and [m].
  double convergence_rotation = 1e-5;
  double convergence_translation = 1e-4;
  /// Correspondence gate on the point-to-plane distance [m]; the nearest plane mean is searched
  /// within this plus one voxel size.
  double max_correspondence_distance = 1.0;
  /// Geman-McClure kernel scale [m], annealed: it starts at max_correspondence_distance / 3
  /// and halves each time the solution settles, down to `kernel_scale_min` (the noise of a good
  /// point-to-plane match), where the final convergence is reached.
  double kernel_scale_min = 0.05;
  /// Kernel scale the annealing starts at [m]; 0: max_correspondence_distance / 3. A small
  /// start keeps the solve in the basin of its initial pose (a refinement).
  double kernel_scale_start = 0.0;
  /// Measurement noise of one point along the plane normal [m]. When > 0, each correspondence
  /// is weighted by noise^2 / (noise^2 + thickness^2), so sharp planes count more than rough
  /// ones (the normal-direction part of a GICP-style covariance). 0 = equal weights.
  double point_noise = 0.0;
  /// Fewer inlier correspondences than this: the result is not usable.
  int min_correspondences = 50;
  /// Degeneracy (Zhang, Kaess and Singh 2016): the Hessian is eigen-analysed with its rotation
  /// part scaled by the RMS range of the source points (so all six directions are in metres of
  /// point displacement) and divided by the summed weights; a direction whose eigenvalue is
  /// below this is degenerate (1 = every point constrains it fully, as a plane facing along
  /// it would). The update is solved only in the constrained directions (the pose keeps the
  /// anchor -- the prediction -- in the others) and `information` carries nothing there.
  /// 0: off.
  double degeneracy_threshold = 0.0;
  /// Solve for the rotation only (the translation stays at T_init's): a first stage for a
  /// prediction whose rotation is off, where a full solve would trade the rotation error for a
  /// slide along a weakly constrained direction.
  bool rotation_only = false;
  /// After a step of at least 1 cm or 1 mrad, the next linearization uses about this many of the
  /// source points (every n / coarse_points-th); steps below that, and the convergence, use them
  /// all. 0: always all.
  int coarse_points = 0;
};

/// The outcome of one registration, as a value.
///
/// `information` is the Gauss-Newton Hessian sum_i w_i J_i^T J_i divided by the weighted
/// residual variance, for the perturbation T <- T * (Exp(dtheta), dp) with dp in the SOURCE
/// frame, order [dp, dtheta] -- the tangent of the relative-pose residual
/// LogDecoupled(T_meas^-1 * T). Residuals are treated as independent, so it is optimistic; the
/// back end may scale it.
struct RegistrationResult {
  SE3 T_target_source;
  Matrix6d information = Matrix6d::Zero();
  /// Inliers: correspondences with |point-to-plane distance| < 3 * the final kernel scale.
  double fitness = 0.0;  ///< RMS point-to-plane distance of the inliers [m]
  double overlap = 0.0;  ///< inliers / source points
  int num_inliers = 0;
  int iterations = 0;
  /// Source points linearized over all iterations (the solve's work; see coarse_points).
  long long linearized_points = 0;
  bool converged = false;
  /// Smallest eigenvalue of the (unscaled) Hessian relative to its largest: near 0 means a
  /// direction the geometry does not constrain (corridor, open field).
  double conditioning = 0.0;
  /// Degenerate directions at the solution (see RegistrationOptions::degeneracy_threshold):
  /// unit vectors over [dp, lever_arm * dtheta], eigenvalues ascending.
  int num_degenerate = 0;
  Eigen::Matrix<double, 6, Eigen::Dynamic> degenerate_directions;
  /// Smallest eigenvalue of the scaled, weight-normalised Hessian (0 when not computed).
  double min_scaled_eigenvalue = 0.0;
  double lever_arm = 1.0;  ///< RMS range of the source points [m]
  /// True when converged (or out of iterations with a last step < 1 mrad and 1 cm) with enough
  /// inliers and finite numbers.
  bool usable = false;
};

/// `T_anchor` (default: T_init) is the pose whose components are kept in degenerate
/// directions: the prediction, when the registration starts from another hypothesis.
RegistrationResult RegisterPointToPlane(const std::vector<Eigen::Vector3d>& source,
                                        const VoxelPlaneMap& target, const SE3& T_init,
                                        const RegistrationOptions& options,
                                        const SE3* T_anchor = nullptr);

/// Information of a pose known to `sigma_m` (1 sigma, metres of point displacement at the
/// result's lever arm) in the result's degenerate directions only, same tangent as
/// `information`: what a prediction adds where the geometry gives nothing.
Matrix6d DegenerateInformation(const RegistrationResult& result, double sigma_m);

}  // namespace fusemap::frontend
