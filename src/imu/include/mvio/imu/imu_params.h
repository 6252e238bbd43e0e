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

  /// False, with the reason in *why, if a density is not finite and positive or gravity is
  /// not finite or implausibly large (|g| > 100 m/s^2).
  bool validate(std::string* why) const;
  /// validate() or throw InputError with its reason, naming `source` (a file or an API).
  void validateOrThrow(const std::string& source) const;

  /// Sigma_eta of Knowl 3 for one sample held over dt: diag(sigma_g^2 I, sigma_a^2 I) / dt.
  Mat6 discreteMeasurementCovariance(double dt) const;
  /// Covariance of the bias change over dt_ij (Knowl 7, item 3): dt_ij diag(sigma_bg^2 I,
  /// sigma_ba^2 I), order [b_g, b_a].
  Mat6 biasRandomWalkCovariance(double dt_ij) const;
};

}  // namespace mvio
