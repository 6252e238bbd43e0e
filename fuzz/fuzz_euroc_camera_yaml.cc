// readEurocCameraYaml (EuRoC cam0/sensor.yaml): bad input is an InputError; an accepted
// calibration is complete and plausible (calibration_checks.h).
#include <mvio/io/dataset.h>

#include "calibration_checks.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string path = mvio::fuzz::writeInput(data, size, "sensor.yaml");
  try {
    mvio::fuzz::checkCalibration(mvio::readEurocCameraYaml(path), path);
  } catch (const mvio::InputError& e) {
    mvio::fuzz::checkNamesFile(e, path);
  }
  return 0;
}
