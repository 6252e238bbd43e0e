#pragma once
/// IMU samples and biases.
#include <mvio/core/time.h>
#include <mvio/core/types.h>

namespace mvio {

/// One IMU reading in the body (IMU) frame, as in EuRoC imu0/data.csv.
struct ImuSample {
  Timestamp t_ns = 0;           ///< nanoseconds
  Vec3 omega_b = Vec3::Zero();  ///< measured angular velocity [rad/s]
  Vec3 acc_b = Vec3::Zero();    ///< measured specific force R_w_b^T (a_w - g_w) [m/s^2]
};

/// Gyroscope and accelerometer biases b = [b_g, b_a]. Tangent order [b_g, b_a] (6),
/// additive: b <- b + db. (GTSAM orders its bias [b_a, b_g]; mvio follows the paper.)
class ImuBias {
 public:
  static constexpr int kDim = 6;
  using Tangent = Vec6;

  ImuBias() : gyro_(Vec3::Zero()), acc_(Vec3::Zero()) {}
  ImuBias(const Vec3& gyro, const Vec3& acc) : gyro_(gyro), acc_(acc) {}
  static ImuBias fromVector(const Vec6& b) { return ImuBias(b.head<3>(), b.tail<3>()); }

  const Vec3& gyro() const { return gyro_; }  ///< [rad/s]
  const Vec3& acc() const { return acc_; }    ///< [m/s^2]
  Vec6 vector() const {
    Vec6 b;
    b << gyro_, acc_;
    return b;
  }

  ImuBias retract(const Vec6& d) const { return ImuBias(gyro_ + d.head<3>(), acc_ + d.tail<3>()); }
  Vec6 local(const ImuBias& o, Mat6* J_o = nullptr) const {
    if (J_o) J_o->setIdentity();
    return o.vector() - vector();
  }

 private:
  Vec3 gyro_;
  Vec3 acc_;
};

}  // namespace mvio
