#pragma once
/// IMU readings sampled from a trajectory, with optional white noise and bias random walks
/// drawn from a seeded generator (deterministic for a given seed).
#include <cstdint>
#include <vector>

#include <mvio/imu/imu_params.h>
#include <mvio/imu/imu_types.h>
#include <mvio/sim/trajectory.h>

namespace mvio::sim {

/// What a noise-free reading is.
enum class ImuReading {
  /// The angular velocity and specific force at the sample's instant. Integrating them held
  /// over each interval (as preintegration does) leaves a first-order discretisation error.
  kInstantaneous,
  /// The readings that, held over [t_k, t_k+1) as in Knowl 2, reproduce the true rotation
  /// and velocity at t_k+1 exactly: omega = Log(R_k^T R_k+1) / dt and
  /// a = R_k^T (v_k+1 - v_k - g dt) / dt (the position then follows the trapezoidal rule).
  /// Like an IMU that reports increments (delta angle / delta velocity) rather than
  /// instantaneous values; with it, a consistency test measures the estimator and not the
  /// simulator's discretisation.
  kIntervalConsistent,
};

struct ImuSimOptions {
  double rate_hz = 200.0;         ///< sampling rate [Hz]
  double duration_s = 10.0;       ///< samples at t0, t0 + 1/rate, ... while t <= t0 + duration
  Timestamp t0_ns = 0;            ///< first timestamp [ns]
  ImuParams params;               ///< noise densities and gravity
  bool add_noise = false;         ///< white noise with the densities of `params`
  bool bias_random_walk = false;  ///< let the bias drift with the random walks of `params`
  ImuBias initial_bias;           ///< bias at t0 (added to every reading)
  ImuReading reading = ImuReading::kInstantaneous;
  std::uint64_t seed = 1;
};

struct SimulatedImu {
  std::vector<ImuSample> samples;
  std::vector<ImuBias> true_bias;  ///< the bias in effect at each sample
};

/// Sample k has timestamp t0 + round(k * 1e9 / rate) ns and the exact reading of the
/// trajectory at that instant (plus bias and noise). The discrete white noise has covariance
/// sigma^2 / dt (Knowl 3); the bias steps by sqrt(dt) sigma_b N(0, I).
SimulatedImu simulateImu(const Trajectory& trajectory, const ImuSimOptions& options);

/// The exact motion when the reading (omega_b, acc_b) is held constant over dt from state x
/// (the model the preintegration assumes): R' = R Exp(w dt), v' = v + g dt + R a dt,
/// p' = p + v dt + g dt^2/2 + R a dt^2/2. For a noise-free discrete ground truth.
NavState propagateHeldReading(const NavState& x, const Vec3& omega_b, const Vec3& acc_b, double dt,
                              const Vec3& gravity_w);

}  // namespace mvio::sim
