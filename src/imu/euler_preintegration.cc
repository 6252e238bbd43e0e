#include <algorithm>
#include <cmath>

#include <fmt/format.h>

#include <mvio/core/error.h>
#include <mvio/geometry/so3.h>
#include <mvio/imu/euler_preintegration.h>

namespace mvio {
namespace {

Mat3 rotX(double a) {
  const double c = std::cos(a), s = std::sin(a);
  Mat3 R;
  R << 1, 0, 0, 0, c, -s, 0, s, c;
  return R;
}
Mat3 rotY(double a) {
  const double c = std::cos(a), s = std::sin(a);
  Mat3 R;
  R << c, 0, s, 0, 1, 0, -s, 0, c;
  return R;
}
Mat3 rotZ(double a) {
  const double c = std::cos(a), s = std::sin(a);
  Mat3 R;
  R << c, -s, 0, s, c, 0, 0, 0, 1;
  return R;
}

}  // namespace

Mat3 eulerZyxToRotation(const Vec3& theta) {
  return rotZ(theta.z()) * rotY(theta.y()) * rotX(theta.x());
}

Vec3 rotationToEulerZyx(const Mat3& R) {
  const double pitch = std::asin(std::clamp(-R(2, 0), -1.0, 1.0));
  const double roll = std::atan2(R(2, 1), R(2, 2));
  const double yaw = std::atan2(R(1, 0), R(0, 0));
  return Vec3(roll, pitch, yaw);
}

Mat3 eulerRateMatrixInverse(const Vec3& theta, const Vec3& omega, Mat3* J) {
  const double sr = std::sin(theta.x()), cr = std::cos(theta.x());
  const double sp = std::sin(theta.y()), cp = std::cos(theta.y());
  const double tp = sp / cp;
  // omega_b = E' theta_dot with E' = [1 0 -sp; 0 cr sr cp; 0 -sr cr cp].
  Mat3 Einv;
  Einv << 1.0, sr * tp, cr * tp,  //
      0.0, cr, -sr,               //
      0.0, sr / cp, cr / cp;
  if (J) {
    const double w1 = omega.y(), w2 = omega.z();
    const double a = sr * w1 + cr * w2;  // appears in rows 0 and 2
    const double b = cr * w1 - sr * w2;
    *J << b * tp, a / (cp * cp), 0.0,  //
        -a, 0.0, 0.0,                  //
        b / cp, a * sp / (cp * cp), 0.0;
  }
  return Einv;
}

EulerPreintegratedImu::EulerPreintegratedImu(const ImuParams& params, const ImuBias& bias_hat)
    : params_(params) {
  params_.validateOrThrow("EulerPreintegratedImu");
  reset(bias_hat);
}

void EulerPreintegratedImu::reset(const ImuBias& bias_hat) {
  if (!bias_hat.vector().allFinite()) {
    throw InputError("EulerPreintegratedImu", 0, "bias_hat", "the bias is not finite");
  }
  bias_hat_ = bias_hat;
  dt_ij_ = 0.0;
  theta_.setZero();
  dv_.setZero();
  dp_.setZero();
  cov_.setZero();
}

void EulerPreintegratedImu::integrate(const Vec3& omega_b, const Vec3& acc_b, double dt) {
  if (!std::isfinite(dt) || dt <= 0.0) {
    throw InputError("EulerPreintegratedImu::integrate", 0, "dt",
                     fmt::format("must be finite and > 0 s, got {}", dt));
  }
  if (!omega_b.allFinite() || !acc_b.allFinite()) {
    throw InputError("EulerPreintegratedImu::integrate", 0, "omega_b/acc_b",
                     "non-finite IMU reading");
  }
  const Vec3 w = omega_b - bias_hat_.gyro();
  const Vec3 a = acc_b - bias_hat_.acc();
  const double dt2 = dt * dt;

  const Mat3 Rx = rotX(theta_.x()), Ry = rotY(theta_.y()), Rz = rotZ(theta_.z());
  const Mat3 R = Rz * Ry * Rx;
  const Vec3 Ra = R * a;
  Mat3 J_rate;  // d(E'^-1 w)/d theta
  const Mat3 Einv = eulerRateMatrixInverse(theta_, w, &J_rate);
  // d(R a)/d theta, column by column: dRx/droll = Rx e1^ etc.
  Mat3 J_Ra;
  J_Ra.col(0) = R * Vec3::UnitX().cross(a);
  J_Ra.col(1) = Rz * Ry * Vec3::UnitY().cross(Rx * a);
  J_Ra.col(2) = Rz * Vec3::UnitZ().cross(Ry * Rx * a);

  Mat9 F = Mat9::Identity();
  F.block<3, 3>(0, 0) += dt * J_rate;
  F.block<3, 3>(3, 0) = dt * J_Ra;
  F.block<3, 3>(6, 0) = (0.5 * dt2) * J_Ra;
  F.block<3, 3>(6, 3) = dt * Mat3::Identity();
  Eigen::Matrix<double, 9, 6> G = Eigen::Matrix<double, 9, 6>::Zero();
  G.block<3, 3>(0, 0) = dt * Einv;
  G.block<3, 3>(3, 3) = dt * R;
  G.block<3, 3>(6, 3) = (0.5 * dt2) * R;
  cov_ = F * cov_ * F.transpose() + G * params_.discreteMeasurementCovariance(dt) * G.transpose();
  cov_ = 0.5 * (cov_ + cov_.transpose()).eval();

  dp_ += dt * dv_ + (0.5 * dt2) * Ra;
  dv_ += dt * Ra;
  theta_ += dt * (Einv * w);
  dt_ij_ += dt;
}

}  // namespace mvio
