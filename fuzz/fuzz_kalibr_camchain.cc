// readKalibrCamchain (Kalibr camchain / imucam chain YAML, entry cam0): bad input is an
// InputError; an accepted calibration is complete and plausible (calibration_checks.h).
#include <mvio/io/dataset.h>

#include "calibration_checks.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string path = mvio::fuzz::writeInput(data, size, "camchain.yaml");
  try {
    mvio::fuzz::checkCalibration(mvio::readKalibrCamchain(path), path);
  } catch (const mvio::InputError& e) {
    mvio::fuzz::checkNamesFile(e, path);
  }
  return 0;
}
