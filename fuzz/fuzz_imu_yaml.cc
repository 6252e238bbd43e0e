// readImuSensorYaml (EuRoC imu0/sensor.yaml, or a Kalibr IMU YAML with the keys under imu0):
// bad input is an InputError; the four densities it returns are finite and positive, and the
// other fields of the base parameters are kept (mvio/io/euroc.h).
#include <cmath>

#include <mvio/io/euroc.h>

#include "fuzz_support.h"

namespace {
bool positiveDensity(double v) { return std::isfinite(v) && v > 0.0; }
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string path = mvio::fuzz::writeInput(data, size, "sensor.yaml");
  mvio::ImuParams base;
  base.gravity_w = mvio::Vec3(0.0, 0.0, -9.80665);
  try {
    const mvio::ImuParams p = mvio::readImuSensorYaml(path, base);
    MVIO_FUZZ_CHECK(positiveDensity(p.gyro_noise_density));
    MVIO_FUZZ_CHECK(positiveDensity(p.accel_noise_density));
    MVIO_FUZZ_CHECK(positiveDensity(p.gyro_random_walk));
    MVIO_FUZZ_CHECK(positiveDensity(p.accel_random_walk));
    MVIO_FUZZ_CHECK(p.gravity_w == base.gravity_w);
  } catch (const mvio::InputError& e) {
    mvio::fuzz::checkNamesFile(e, path);
  }
  return 0;
}
