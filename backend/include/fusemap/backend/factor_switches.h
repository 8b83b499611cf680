// The factor types of the key-frame graph and which of them a graph uses: one set of switches
// for the graph, the pipeline's configuration and its ablation.
#pragma once

namespace fusemap {

/// kGnssError: the prior and the links of the GNSS error state (gnss_bias_factor.h), switched with
/// the fixes (kGnss) but reported and scaled apart from them. kLidarJitter: the priors of the
/// front end's per-key-frame error (lidar_jitter_factor.h), switched with the lidar odometry
/// (kLidar) but reported and scaled apart from its steps.
enum class FactorType {
  kPrior,
  kLidar,
  kGnss,
  kImu,
  kLoop,
  kWheel,
  kOdometry,
  kGnssError,
  kLidarJitter
};
constexpr int kNumFactorTypes = 9;
const char* FactorTypeName(FactorType type);

struct FactorSwitches {
  bool prior = true;
  bool lidar = true;
  bool gnss = true;
  bool imu = true;
  bool loop = true;
  bool wheel = true;     ///< wheel-speed (encoder) factors with the gyro
  bool odometry = true;  ///< relative poses of an external odometry (`fusemap run --odometry`)
  bool Enabled(FactorType type) const;
};

}  // namespace fusemap
