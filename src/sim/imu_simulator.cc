#include <cmath>
#include <random>

#include <mvio/core/assert.h>
#include <mvio/core/random.h>
#include <mvio/sim/imu_simulator.h>

namespace mvio::sim {

SimulatedImu simulateImu(const Trajectory& trajectory, const ImuSimOptions& o) {
  MVIO_ASSERT(o.rate_hz > 0.0 && o.duration_s >= 0.0, "rate {} Hz, duration {} s", o.rate_hz,
              o.duration_s);
  std::mt19937_64 rng(o.seed);
  std::normal_distribution<double> n01(0.0, 1.0);
  const auto randn3 = [&] { return normal3ZYX(rng, n01); };

  SimulatedImu out;
  const auto n = static_cast<std::size_t>(std::floor(o.duration_s * o.rate_hz + 1e-9)) + 1;
  out.samples.reserve(n);
  out.true_bias.reserve(n);
  ImuBias bias = o.initial_bias;
  for (std::size_t k = 0; k < n; ++k) {
    const Timestamp t_ns = o.t0_ns + std::llround(static_cast<double>(k) * 1e9 / o.rate_hz);
    if (k > 0 && o.bias_random_walk) {
      const double dt = nsToSeconds(t_ns - out.samples.back().t_ns);
      // The accelerometer's walk drawn first, then the gyroscope's: the order g++ chose for
      // the two unsequenced constructor arguments these draws used to be.
      const Vec3 walk_a = randn3();
      const Vec3 walk_g = randn3();
      bias = ImuBias(bias.gyro() + std::sqrt(o.params.gyroBiasStepVariance(dt)) * walk_g,
                     bias.acc() + std::sqrt(o.params.accelBiasStepVariance(dt)) * walk_a);
    }
    const TrajectorySample s = trajectory.at(nsToSeconds(t_ns - o.t0_ns));
    ImuSample m;
    m.t_ns = t_ns;
    if (o.reading == ImuReading::kIntervalConsistent) {
      const Timestamp t1_ns = o.t0_ns + std::llround(static_cast<double>(k + 1) * 1e9 / o.rate_hz);
      const double dt = nsToSeconds(t1_ns - t_ns);
      const NavState x1 = trajectory.at(nsToSeconds(t1_ns - o.t0_ns)).state;
      const Mat3 RkT = s.state.rotation().matrix().transpose();
      m.omega_b = logMap(RkT * x1.rotation().matrix()) / dt + bias.gyro();
      m.acc_b = RkT * (x1.velocity() - s.state.velocity() - dt * o.params.gravity_w) / dt +
                bias.acc();
    } else {
      m.omega_b = s.omega_b + bias.gyro();
      m.acc_b = s.specificForce(o.params.gravity_w) + bias.acc();
    }
    if (o.add_noise) {
      // Each reading is held over the interval to the next one: sigma^2 / dt per sample.
      const double dt = 1.0 / o.rate_hz;
      m.omega_b += std::sqrt(o.params.gyroDiscreteVariance(dt)) * randn3();
      m.acc_b += std::sqrt(o.params.accelDiscreteVariance(dt)) * randn3();
    }
    out.samples.push_back(m);
    out.true_bias.push_back(bias);
  }
  return out;
}

NavState propagateHeldReading(const NavState& x, const Vec3& omega_b, const Vec3& acc_b, double dt,
                              const Vec3& gravity_w) {
  const Vec3 Ra = x.rotation() * acc_b;
  return NavState(x.rotation() * SO3::exp(omega_b * dt),
                  x.position() + dt * x.velocity() + 0.5 * dt * dt * (gravity_w + Ra),
                  x.velocity() + dt * (gravity_w + Ra));
}

}  // namespace mvio::sim
