// The block-sparse propagation (rotated and gamma coordinates) equals a plain dense propagation
// P <- F P F^T + B Q B^T with the 15x15 F and 15x18 B written out as in math.md (with the exact
// E = Exp(w dt)^T, J_r(w dt) and the per-step noise 2 sigma^2 / dt of the implementation).
#include <gtest/gtest.h>

#include "fusemap/core/so3.h"
#include "fusemap/preintegration/imu_preintegration.h"
#include "fusemap/preintegration/imu_scenario.h"

namespace fusemap {
namespace {

using Eigen::Matrix3d;
using Eigen::Vector3d;

Matrix15d DenseCovariance(const std::vector<ImuSample>& s, const ImuNoise& n, const Vector3d& ba,
                          const Vector3d& bg) {
  Matrix15d P = Matrix15d::Zero();
  Eigen::Quaterniond q = Eigen::Quaterniond::Identity();
  const Matrix3d I = Matrix3d::Identity();
  for (size_t k = 0; k + 1 < s.size(); ++k) {
    const double dt = NsToSec(s[k + 1].t_ns - s[k].t_ns);
    const Vector3d w = 0.5 * (s[k].gyro + s[k + 1].gyro) - bg;
    const Matrix3d Rk = q.toRotationMatrix();
    const Eigen::Quaterniond q1 = (q * so3::ExpQ(w * dt)).normalized();
    const Matrix3d Rk1 = q1.toRotationMatrix();
    const Matrix3d Ak = Rk * so3::Hat(s[k].acc - ba);
    const Matrix3d Ak1 = Rk1 * so3::Hat(s[k + 1].acc - ba);
    const Matrix3d E = so3::Exp(w * dt).transpose();
    const Matrix3d G = so3::RightJacobian(w * dt);
    Matrix15d F = Matrix15d::Identity();
    Eigen::Matrix<double, 15, 18> B = Eigen::Matrix<double, 15, 18>::Zero();
    F.block<3, 3>(0, 3) = -0.25 * dt * dt * (Ak + Ak1 * E);
    F.block<3, 3>(0, 6) = dt * I;
    F.block<3, 3>(0, 9) = -0.25 * dt * dt * (Rk + Rk1);
    F.block<3, 3>(0, 12) = 0.25 * dt * dt * dt * Ak1 * G;
    F.block<3, 3>(3, 3) = E;
    F.block<3, 3>(3, 12) = -dt * G;
    F.block<3, 3>(6, 3) = -0.5 * dt * (Ak + Ak1 * E);
    F.block<3, 3>(6, 9) = -0.5 * dt * (Rk + Rk1);
    F.block<3, 3>(6, 12) = 0.5 * dt * dt * Ak1 * G;
    B.block<3, 3>(0, 0) = 0.25 * dt * dt * Rk;
    B.block<3, 3>(0, 3) = -0.125 * dt * dt * dt * Ak1 * G;
    B.block<3, 3>(0, 6) = 0.25 * dt * dt * Rk1;
    B.block<3, 3>(0, 9) = -0.125 * dt * dt * dt * Ak1 * G;
    B.block<3, 3>(3, 3) = 0.5 * dt * G;
    B.block<3, 3>(3, 9) = 0.5 * dt * G;
    B.block<3, 3>(6, 0) = 0.5 * dt * Rk;
    B.block<3, 3>(6, 3) = -0.25 * dt * dt * Ak1 * G;
    B.block<3, 3>(6, 6) = 0.5 * dt * Rk1;
    B.block<3, 3>(6, 9) = -0.25 * dt * dt * Ak1 * G;
    B.block<3, 3>(9, 12) = dt * I;
    B.block<3, 3>(12, 15) = dt * I;
    Eigen::Matrix<double, 18, 1> Q;
    const double qa = 2.0 * n.acc_white * n.acc_white / dt,
                 qg = 2.0 * n.gyro_white * n.gyro_white / dt;
    Q << qa, qa, qa, qg, qg, qg, qa, qa, qa, qg, qg, qg,
        Vector3d::Constant(n.acc_bias_rw * n.acc_bias_rw / dt),
        Vector3d::Constant(n.gyro_bias_rw * n.gyro_bias_rw / dt);
    P = F * P * F.transpose() + B * Q.asDiagonal() * B.transpose();
    q = q1;
  }
  return P;
}

TEST(PreintegrationCovariance, BlockSparsePropagationEqualsTheDenseOne) {
  const ImuScenario sc = ImuScenario::ConstantRateAndAcceleration(
      so3::ExpQ(Vector3d(0.3, -0.6, 1.0)), Vector3d::Zero(), Vector3d(2, 1, 0),
      Vector3d(0.7, -0.9, 1.4), Vector3d(1.5, -2.0, 0.4));
  ImuSimOptions o;
  o.add_noise = true;
  o.ba0 = Vector3d(0.05, 0.1, -0.08);
  o.bg0 = Vector3d(0.01, -0.02, 0.015);
  // Irregular steps: the gamma transform must follow the changing dt.
  auto samples = SimulateImu(sc, 0.0, 1.5, o);
  for (size_t k = 1; k + 1 < samples.size(); k += 3) samples[k].t_ns += 1'300'000;
  ImuNoise n;
  n.acc_white = 0.03;
  n.gyro_white = 0.004;
  n.acc_bias_rw = 0.02;
  n.gyro_bias_rw = 0.001;
  const Vector3d ba(0.04, 0.09, -0.07), bg(0.011, -0.019, 0.014);
  const auto pre = ImuPreintegration::FromSamples(samples, n, ba, bg);
  const Matrix15d dense = DenseCovariance(samples, n, ba, bg);
  const Matrix15d sparse = pre.covariance();
  for (int r = 0; r < 5; ++r) {
    for (int c = 0; c < 5; ++c) {
      const Matrix3d d = dense.block<3, 3>(3 * r, 3 * c), s = sparse.block<3, 3>(3 * r, 3 * c);
      const double scale = std::sqrt(dense.block<3, 3>(3 * r, 3 * r).norm() *
                                     dense.block<3, 3>(3 * c, 3 * c).norm());
      EXPECT_LT((d - s).norm(), 1e-9 * scale) << "block (" << r << ", " << c << ")\ndense\n"
                                              << d << "\nsparse\n"
                                              << s;
    }
  }
}

}  // namespace
}  // namespace fusemap
