#pragma once
/// Smooth trajectories with analytic derivatives, so that IMU readings are exact.
#include <mvio/geometry/nav_state.h>

namespace mvio::sim {

/// The true motion of the body frame at one instant.
struct TrajectorySample {
  NavState state;  ///< R_w_b, p_w_b, v_w
  Vec3 acc_w;      ///< d v_w / dt [m/s^2]
  Vec3 omega_b;    ///< body angular velocity: R^T dR/dt = omega_b^ [rad/s]

  /// The specific force an ideal accelerometer measures: R_w_b^T (a_w - g_w).
  Vec3 specificForce(const Vec3& gravity_w) const {
    return state.rotation().matrix().transpose() * (acc_w - gravity_w);
  }
};

class Trajectory {
 public:
  virtual ~Trajectory() = default;
  virtual TrajectorySample at(double t) const = 0;
};

/// A circle of radius `radius` in the horizontal plane travelled at angular rate `rate`,
/// with a sinusoidal height, heading along the tangent, and sinusoidal roll and pitch
/// oscillations on top: a smooth 3D motion that excites every axis of the IMU. This is the
/// shape of the paper's simulated scenario (Knowl 10).
struct CircleParams {
  double radius = 5.0;            ///< [m]
  double rate = 0.3;              ///< angular rate around the circle [rad/s]
  double height = 1.5;            ///< mean height [m]
  double height_amplitude = 0.5;  ///< [m]
  double height_frequency = 0.9;  ///< [rad/s]
  double roll_amplitude = 0.15;   ///< [rad]
  double roll_frequency = 1.1;    ///< [rad/s]
  double pitch_amplitude = 0.1;   ///< [rad]
  double pitch_frequency = 0.7;   ///< [rad/s]
  double yaw_amplitude = 0.2;     ///< oscillation around the tangent heading [rad]
  double yaw_frequency = 0.5;     ///< [rad/s]
};

class CircleTrajectory final : public Trajectory {
 public:
  explicit CircleTrajectory(const CircleParams& p = CircleParams()) : p_(p) {}
  TrajectorySample at(double t) const override;
  const CircleParams& params() const { return p_; }

 private:
  CircleParams p_;
};

/// Orientation and body rates from ZYX Euler angles (roll, pitch, yaw) and their rates.
void eulerZyxKinematics(const Vec3& angles, const Vec3& rates, SO3* R_w_b, Vec3* omega_b);

}  // namespace mvio::sim
