#include <cmath>

#include <fmt/format.h>

#include <mvio/core/error.h>
#include <mvio/imu/imu_params.h>

namespace mvio {

bool ImuParams::validate(std::string* why) const {
  const auto fail = [&](const std::string& msg) {
    if (why) *why = msg;
    return false;
  };
  const struct {
    const char* name;
    double value;
    const char* unit;
  } densities[] = {
      {"gyro_noise_density", gyro_noise_density, "rad/(s sqrt(Hz))"},
      {"accel_noise_density", accel_noise_density, "m/(s^2 sqrt(Hz))"},
      {"gyro_random_walk", gyro_random_walk, "rad/(s^2 sqrt(Hz))"},
      {"accel_random_walk", accel_random_walk, "m/(s^3 sqrt(Hz))"},
  };
  for (const auto& d : densities) {
    if (!std::isfinite(d.value) || d.value <= 0.0) {
      return fail(fmt::format("{} must be a finite positive density in {}, got {}", d.name, d.unit,
                              d.value));
    }
  }
  if (!gravity_w.allFinite()) return fail("gravity_w must be finite");
  if (gravity_w.norm() > 100.0) {
    return fail(fmt::format("gravity_w has norm {} m/s^2; expected about 9.81", gravity_w.norm()));
  }
  return true;
}

void ImuParams::validateOrThrow(const std::string& source) const {
  std::string why;
  if (!validate(&why)) throw InputError(source, 0, "", "invalid IMU parameters: " + why);
}

Mat6 ImuParams::discreteMeasurementCovariance(double dt) const {
  Mat6 S = Mat6::Zero();
  S.topLeftCorner<3, 3>().diagonal().setConstant(gyroDiscreteVariance(dt));
  S.bottomRightCorner<3, 3>().diagonal().setConstant(accelDiscreteVariance(dt));
  return S;
}

Mat6 ImuParams::biasRandomWalkCovariance(double dt_ij) const {
  Mat6 S = Mat6::Zero();
  S.topLeftCorner<3, 3>().diagonal().setConstant(gyroBiasStepVariance(dt_ij));
  S.bottomRightCorner<3, 3>().diagonal().setConstant(accelBiasStepVariance(dt_ij));
  return S;
}

}  // namespace mvio
