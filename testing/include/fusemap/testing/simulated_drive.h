// A simulated drive and the measurements of its key-frame graph, shared by tests and
// benchmarks (no fusemap library or app links it): laps of a circle with vertical waves and
// sinusoidal roll and pitch (closed form, so the IMU samples are exact derivatives), lidar
// odometry between consecutive key frames (lidar frame), GNSS fixes with a lever arm, IMU
// pre-integrations and loop closures to the previous lap. Every measurement is drawn from exactly
// the noise model its factor assumes, with a seeded generator.
#pragma once

#include <cstdint>
#include <memory>
#include <vector>

#include "fusemap/core/se3.h"
#include "fusemap/core/types.h"
#include "fusemap/factors/relative_pose_factor.h"
#include "fusemap/preintegration/imu_noise.h"
#include "fusemap/preintegration/imu_preintegration.h"

namespace fusemap {

class KeyFrameGraph;

struct SimulatedDriveOptions {
  int num_keyframes = 1913;
  double keyframe_dt_s = 0.25;
  double imu_rate_hz = 100.0;
  double radius_m = 100.0;
  double speed_mps = 8.0;
  double wave_height_m = 2.0;
  int loop_every = 25;  ///< one loop closure per this many key frames, from the second lap on
  double lidar_sigma_p = 0.05, lidar_sigma_theta = 0.003;  ///< [m], [rad]
  double loop_sigma_p = 0.10, loop_sigma_theta = 0.01;
  double gnss_sigma_h = 0.3, gnss_sigma_v = 0.6;  ///< [m]
  int gnss_every = 1;                             ///< a fix every this many key frames
  bool imu = true;                                ///< synthesize IMU and pre-integrate
  ImuNoise imu_noise;
  Eigen::Vector3d true_ba{0.05, -0.03, 0.02};  ///< initial true biases
  Eigen::Vector3d true_bg{0.002, -0.001, 0.0015};
  // Perturbation of the initial states around the truth (biases start at zero).
  double init_sigma_p = 0.5, init_sigma_theta = 0.02, init_sigma_v = 0.3;
  SE3 T_b_l{Eigen::Quaterniond(Eigen::AngleAxisd(0.02, Eigen::Vector3d::UnitZ())),
            Eigen::Vector3d(0.8, 0.0, 1.2)};
  Eigen::Vector3d p_b_a{0.3, -0.2, 1.5};
  uint32_t seed = 7;
};

struct SimulatedDrive {
  struct Relative {
    int i, j;
    SE3 T;                ///< lidar odometry: T_li_lj; loops: T_bi_bj
    Matrix6d covariance;  ///< in the frame of T
  };
  struct Gnss {
    int k;
    Eigen::Vector3d p_n;
    Eigen::Matrix3d cov;
  };
  SimulatedDriveOptions options;
  std::vector<NavState> truth;
  std::vector<NavState> initial;
  NavState prior;  ///< measured first state (truth + prior noise)
  Matrix6d prior_pose_cov;
  Eigen::Matrix<double, 9, 9> prior_speed_bias_cov;
  std::vector<Relative> lidar;  ///< lidar[k-1] joins k-1 and k
  std::vector<Relative> loops;
  std::vector<Gnss> gnss;
  std::vector<std::shared_ptr<ImuPreintegration>> imu;  ///< imu[k-1] joins k-1 and k
  std::vector<ImuSample> imu_samples;
};

SimulatedDrive SimulateDrive(const SimulatedDriveOptions& options);

/// Adds key frame k of the drive and every factor that ends at k (the prior at k = 0, lidar and
/// IMU from k-1, GNSS at k, loops closing at k); call for k = 0, 1, ... in order. The graph shares
/// the drive's IMU pre-integrations and re-linearizes them in place: one drive per graph.
void AddToGraph(const SimulatedDrive& drive, int k, KeyFrameGraph& graph);
/// Only the factors that end at key frame k (AddToGraph without the key frame): for graphs whose
/// key frames are all added first and whose factors then arrive in another order.
void AddFactorsToGraph(const SimulatedDrive& drive, int k, KeyFrameGraph& graph);

/// The true pose of the closed-form trajectory at time t [s], its velocity, acceleration and body
/// angular rate (exposed for tests of the generator).
struct TrajectoryPoint {
  SE3 T_w_b;
  Eigen::Vector3d v_w, a_w, omega_b;
};
TrajectoryPoint SimulatedTrajectory(const SimulatedDriveOptions& options, double t_s);

}  // namespace fusemap
