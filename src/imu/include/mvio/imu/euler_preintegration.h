#pragma once
/// Euler-angle preintegration (paper appendix E, Knowl 8): the baseline the on-manifold
/// version is compared against. The relative rotation dR_ik = Rz(yaw) Ry(pitch) Rx(roll)
/// (ZYX) is integrated as theta <- theta + E'(theta)^-1 (omega - b_g) dt, a first-order
/// scheme that is singular at pitch = +-pi/2. Velocity and position increments are as in the
/// on-manifold version. The covariance is over [dtheta, dv, dp] (Euler-angle coordinates).
#include <mvio/imu/imu_params.h>
#include <mvio/imu/imu_types.h>

namespace mvio {

/// R = Rz(theta.z) Ry(theta.y) Rx(theta.x), theta = (roll, pitch, yaw).
Mat3 eulerZyxToRotation(const Vec3& theta);
/// Inverse of eulerZyxToRotation, pitch in [-pi/2, pi/2].
Vec3 rotationToEulerZyx(const Mat3& R);
/// E'(theta)^-1: maps body angular velocity to ZYX Euler-angle rates. Singular at
/// cos(pitch) = 0. If J is non-null it receives d(E'^-1 omega)/d theta.
Mat3 eulerRateMatrixInverse(const Vec3& theta, const Vec3& omega = Vec3::Zero(), Mat3* J = nullptr);

class EulerPreintegratedImu {
 public:
  explicit EulerPreintegratedImu(const ImuParams& params, const ImuBias& bias_hat = ImuBias());

  /// Throws InputError for dt <= 0 or non-finite input.
  void integrate(const Vec3& omega_b, const Vec3& acc_b, double dt);
  void reset(const ImuBias& bias_hat);

  double dt() const { return dt_ij_; }
  const Vec3& deltaTheta() const { return theta_; }  ///< (roll, pitch, yaw) of dR_ij
  Mat3 deltaR() const { return eulerZyxToRotation(theta_); }
  const Vec3& deltaV() const { return dv_; }
  const Vec3& deltaP() const { return dp_; }
  /// Covariance over [dtheta, dv, dp], propagated through the linearised Euler update.
  const Mat9& covariance() const { return cov_; }

 private:
  ImuParams params_;
  ImuBias bias_hat_;
  double dt_ij_ = 0.0;
  Vec3 theta_;
  Vec3 dv_;
  Vec3 dp_;
  Mat9 cov_;
};

}  // namespace mvio
