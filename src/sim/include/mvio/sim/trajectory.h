#pragma once
/// Smooth trajectories with analytic derivatives, so that IMU readings are exact.
#include <memory>
#include <vector>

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

/// A function of time that holds constant levels and moves from one level to the next along
/// a quintic smoothstep (6u^5 - 15u^4 + 10u^3), so that the value and its first two
/// derivatives are continuous (C2); with its integral from t = 0 in closed form. Used as the
/// pace ds/dt of a time warp (0: at rest, 1: the base trajectory's pace) and as an angle.
class SmoothSteps {
 public:
  explicit SmoothSteps(double initial_level = 0.0) : initial_(initial_level) {}

  /// From `t_start` [s] on, move to `level` over `duration` [s] (> 0). Steps must not
  /// overlap and must be added in time order, at t_start >= 0 (InvariantError otherwise).
  SmoothSteps& step(double t_start, double duration, double level);

  struct Value {
    double f = 0.0;    ///< the value
    double df = 0.0;   ///< its first derivative [1/s]
    double ddf = 0.0;  ///< its second derivative [1/s^2]
  };
  Value at(double t) const;
  /// The integral of the value from 0 to t (negative for t < 0).
  double integral(double t) const;

 private:
  struct Step {
    double t0, duration, from, to;
    double integral_at_t0;  ///< integral from 0 to t0
  };
  double initial_;
  std::vector<Step> steps_;
};

/// The base trajectory with its time warped: the sample at time t is the base's at
/// s(t) = integral_0^t pace, with s' = pace, so that v = v_base(s) s',
/// a = a_base(s) s'^2 + v_base(s) s'', omega_b = omega_base(s) s'. Where the pace is 0 the
/// body is exactly at rest (zero velocity, acceleration and angular rate): the accelerometer
/// sees only gravity, the gyro nothing.
class TimeWarpedTrajectory final : public Trajectory {
 public:
  TimeWarpedTrajectory(std::shared_ptr<const Trajectory> base, SmoothSteps pace);
  TrajectorySample at(double t) const override;
  /// s(t): the base trajectory's time [s].
  double baseTime(double t) const { return pace_.integral(t); }

 private:
  std::shared_ptr<const Trajectory> base_;
  SmoothSteps pace_;
};

/// The base trajectory turned about a fixed body axis by an extra angle:
/// R_w_b(t) = R_base(t) Exp(angle(t) axis_b); position, velocity and acceleration are the
/// base's. omega_b = Exp(angle axis_b)^T omega_base + axis_b angle'.
class TurnedTrajectory final : public Trajectory {
 public:
  /// `axis_b` is normalised (it must not be zero); `angle` in [rad].
  TurnedTrajectory(std::shared_ptr<const Trajectory> base, const Vec3& axis_b, SmoothSteps angle);
  TrajectorySample at(double t) const override;

 private:
  std::shared_ptr<const Trajectory> base_;
  Vec3 axis_b_;
  SmoothSteps angle_;
};

/// The scenario's circle after `rest_s` seconds exactly at rest at its starting pose; then
/// the pace ramps from 0 to 1 over `departure_s` and the circle is travelled as usual (its
/// time lagging by rest_s + departure_s / 2).
std::shared_ptr<const Trajectory> staticStartTrajectory(const CircleParams& circle, double rest_s,
                                                        double departure_s = 3.0);

/// Stop and go: the circle as usual until `stop_at_s`, then the body slows to rest over
/// `stop_s`, stays exactly at rest for `rest_s` (a landing, a hand-held rig put down) and
/// speeds up again over `stop_s` to go on along the circle.
std::shared_ptr<const Trajectory> stopAndGoTrajectory(const CircleParams& circle,
                                                      double stop_at_s, double stop_s,
                                                      double rest_s);

/// Pure rotation in the middle of a run: the circle as usual until `stop_at_s`, then the
/// body slows to rest over `stop_s`, turns in place about its z axis (a yaw swing of
/// +amplitude, then to -amplitude, then back to 0, each leg a smoothstep), and speeds up
/// again over `stop_s` to go on along the circle. Position and base orientation share the
/// warp, so during the turn the translation is exactly zero and the angular rate is the
/// turn's alone.
struct PureRotationParams {
  double stop_at_s = 8.0;   ///< start slowing down [s]
  double stop_s = 2.0;      ///< slowing down, and later speeding up again [s]
  double amplitude = 0.7;   ///< of the yaw swing [rad] (40 deg)
  double out_s = 1.5;       ///< 0 -> +amplitude [s]
  double across_s = 2.5;    ///< +amplitude -> -amplitude [s]
  double back_s = 1.5;      ///< -amplitude -> 0 [s]
  /// The body is at rest from stop_at_s + stop_s; the turn starts then.
  double restStart() const { return stop_at_s + stop_s; }
  /// The turn is over, and the body starts moving again.
  double restEnd() const { return restStart() + out_s + across_s + back_s; }
};
std::shared_ptr<const Trajectory> pureRotationTrajectory(const CircleParams& circle,
                                                         const PureRotationParams& rotation);

/// Orientation and body rates from ZYX Euler angles (roll, pitch, yaw) and their rates.
void eulerZyxKinematics(const Vec3& angles, const Vec3& rates, SO3* R_w_b, Vec3* omega_b);

}  // namespace mvio::sim
