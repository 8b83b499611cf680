#include "fusemap/preintegration/imu_noise.h"

#include <cmath>
#include <sstream>

#include "fusemap/core/error.h"

namespace fusemap {

void ImuNoise::Validate(const std::string& prefix) const {
  const std::pair<const char*, double> fields[] = {{"acc_white", acc_white},
                                                   {"gyro_white", gyro_white},
                                                   {"acc_bias_rw", acc_bias_rw},
                                                   {"gyro_bias_rw", gyro_bias_rw}};
  for (const auto& [name, value] : fields) {
    if (!std::isfinite(value) || value <= 0.0) {
      std::ostringstream os;
      os << "must be a finite density > 0, got " << value;
      throw ConfigError(prefix + "." + name, os.str());
    }
  }
  const std::pair<const char*, const Eigen::Vector3d*> axes[] = {
      {"acc_white_xyz", &acc_white_xyz}, {"gyro_white_xyz", &gyro_white_xyz}};
  for (const auto& [name, xyz] : axes) {
    if (xyz->isZero(0.0)) continue;
    if (!xyz->allFinite() || xyz->minCoeff() <= 0.0) {
      std::ostringstream os;
      os << "must be three finite densities > 0 (or all 0: the scalar), got " << xyz->transpose();
      throw ConfigError(prefix + "." + name, os.str());
    }
  }
  CheckScaleSigma(acc_scale_sigma, prefix + ".acc_scale_sigma");
  CheckScaleSigma(gyro_scale_sigma, prefix + ".gyro_scale_sigma");
}

void CheckScaleSigma(double sigma, const std::string& field) {
  if (!std::isfinite(sigma) || sigma < 0.0 || sigma > kMaxScaleSigma) {
    std::ostringstream os;
    os << "must be a finite scale-factor sigma in [0, " << kMaxScaleSigma << "], got " << sigma;
    throw ConfigError(field, os.str());
  }
}

}  // namespace fusemap
