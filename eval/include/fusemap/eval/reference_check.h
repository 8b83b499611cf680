// A reference is not ground truth until it is checked. A GNSS/INS solution (KITTI's OXTS) gives
// positions and velocities; over a window the change of position must equal the integral of the
// velocity to within the two positions' stated accuracy and the velocity's. Where it does not, the
// positions carry an error of their own (a jump, a slow drift as the receiver's solution moves),
// and a trajectory scored against them inherits it as its "error".
//
// CheckReference compares the two over sliding windows; SmoothReference makes the positions
// consistent with the velocities (a Rauch-Tung-Striebel smoother per axis, positions as
// measurements with their stated accuracy, the integrated velocity as the motion), so an estimate
// can also be scored against a velocity-consistent reference. docs/math.md gives the model.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <vector>

namespace fusemap::eval {

/// One reference state: position and velocity in one world frame, with their 1-sigma accuracy.
struct ReferenceState {
  int64_t t_ns = 0;
  Eigen::Vector3d p_w = Eigen::Vector3d::Zero();
  Eigen::Vector3d v_w = Eigen::Vector3d::Zero();
  double sigma_p_h_m = 0.0;  ///< horizontal position accuracy (per axis) [m]
  double sigma_p_v_m = 0.0;  ///< vertical position accuracy [m]
  double sigma_v_mps = 0.0;  ///< velocity accuracy (per axis) [m/s]
};

struct ReferenceCheckOptions {
  double window_s = 10.0;  ///< span of each window
  double stride_s = 1.0;   ///< start of one window to the next
  /// A window disagrees when |position change - integrated velocity| exceeds this many sigmas of
  /// the difference (both positions' accuracy plus the velocity's accumulated over the window).
  double sigmas = 3.0;
  /// Floors under the stated accuracies, for references that state none or too little.
  double min_sigma_p_m = 0.02;
  double min_sigma_v_mps = 0.01;
  /// GNSS position errors are not white: multipath and satellite geometry make them wander over
  /// tens of seconds. The smoother models each position's error as a first-order Gauss-Markov
  /// process with this correlation time and the stated accuracy as its standard deviation, plus
  /// white noise of white_fraction times that accuracy.
  double position_correlation_s = 60.0;
  double white_fraction = 0.2;
};

/// The worst window: when it starts and ends, the disagreement per axis and what was allowed.
struct ReferenceWindow {
  int64_t t_start_ns = 0;
  int64_t t_end_ns = 0;
  Eigen::Vector3d disagreement_m = Eigen::Vector3d::Zero();  ///< position change - integral of v
  double horizontal_m = 0.0;                                 ///< |disagreement| in x, y
  double allowed_h_m = 0.0;  ///< sigmas * sigma of the horizontal difference
  double vertical_m = 0.0;
  double allowed_v_m = 0.0;
};

struct ReferenceCheck {
  /// RMS of the disagreement per axis over all windows [m].
  Eigen::Vector3d rms_m = Eigen::Vector3d::Zero();
  size_t windows = 0;         ///< windows compared (0: the reference is shorter than one)
  size_t windows_beyond = 0;  ///< windows whose horizontal or vertical disagreement is too big
  double median_horizontal_m = 0.0;
  double max_horizontal_m = 0.0;
  double median_vertical_m = 0.0;
  double max_vertical_m = 0.0;
  ReferenceWindow worst;  ///< the window with the largest ratio of disagreement to allowance
  /// True when no window disagrees beyond its allowance.
  bool consistent() const { return windows_beyond == 0; }
};

/// Throws InputError (file "reference") on fewer than 2 states, stamps not increasing, or
/// non-finite values; ConfigError on a non-positive window or stride.
ReferenceCheck CheckReference(const std::vector<ReferenceState>& states,
                              const ReferenceCheckOptions& options = {});

/// The positions made consistent with the velocities: per axis the state is the position x and the
/// reference's position error b, x_{k+1} = x_k + (v_k + v_{k+1}) dt / 2 + w, w ~ N(0, (sigma_v
/// dt)^2), b_{k+1} = phi b_k + u, phi = exp(-dt / position_correlation_s), Var b = sigma_p^2, and
/// the measured z_k = x_k + b_k + n_k, n_k ~ N(0, (white_fraction sigma_p)^2); filtered forward
/// and smoothed backward (RTS). Returns x, same size and order as `states`.
std::vector<Eigen::Vector3d> SmoothReference(const std::vector<ReferenceState>& states,
                                             const ReferenceCheckOptions& options = {});

}  // namespace fusemap::eval
