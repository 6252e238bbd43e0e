#pragma once
/// IMU noise and gravity, as continuous-time densities (the units of Kalibr / EuRoC
/// sensor.yaml). The discrete conversions of Knowl 3 and Knowl 7 live here and nowhere else.
#include <string>

#include <mvio/core/types.h>

namespace mvio {

struct ImuParams {
  /// Gyroscope white-noise density sigma_g [rad/(s sqrt(Hz))]. Default: ADIS16448 (EuRoC).
  double gyro_noise_density = 1.6968e-4;
  /// Accelerometer white-noise density sigma_a [m/(s^2 sqrt(Hz))].
  double accel_noise_density = 2.0e-3;
  /// Gyroscope bias random walk sigma_bg [rad/(s^2 sqrt(Hz))].
  double gyro_random_walk = 1.9393e-5;
  /// Accelerometer bias random walk sigma_ba [m/(s^3 sqrt(Hz))].
  double accel_random_walk = 3.0e-3;
  /// Gravity in the world frame [m/s^2]; z up by default.
  Vec3 gravity_w = Vec3(0.0, 0.0, -9.81);

  /// The noise of the paper's simulation (Knowl 10): sigma_g = 0.0007, sigma_a = 0.019,
  /// sigma_bg = 0.0004, sigma_ba = 0.012 (units as above), gravity as by default.
  static ImuParams paperSimulation() {
    ImuParams p;
    p.gyro_noise_density = 0.0007;
    p.accel_noise_density = 0.019;
    p.gyro_random_walk = 0.0004;
    p.accel_random_walk = 0.012;
    return p;
  }

  /// False, with the reason in *why, if a density is not finite and positive or gravity is
  /// not finite or implausibly large (|g| > 100 m/s^2).
  bool validate(std::string* why) const;
  /// validate() or throw InputError with its reason, naming `source` (a file or an API).
  void validateOrThrow(const std::string& source) const;

  /// Sigma_eta of Knowl 3 for one sample held over dt: diag(sigma_g^2 I, sigma_a^2 I) / dt.
  Mat6 discreteMeasurementCovariance(double dt) const;
  /// Its diagonal entries: per-axis variance of one held gyro / accelerometer sample.
  double gyroDiscreteVariance(double dt) const {
    return gyro_noise_density * gyro_noise_density / dt;
  }
  double accelDiscreteVariance(double dt) const {
    return accel_noise_density * accel_noise_density / dt;
  }
  /// Per-axis variance of the gyro / accelerometer bias change over dt (random walk).
  double gyroBiasStepVariance(double dt) const { return dt * gyro_random_walk * gyro_random_walk; }
  double accelBiasStepVariance(double dt) const {
    return dt * accel_random_walk * accel_random_walk;
  }
  /// Covariance of the bias change over dt_ij (Knowl 7, item 3): dt_ij diag(sigma_bg^2 I,
  /// sigma_ba^2 I), order [b_g, b_a].
  Mat6 biasRandomWalkCovariance(double dt_ij) const;
};

}  // namespace mvio
