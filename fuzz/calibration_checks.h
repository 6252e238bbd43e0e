#pragma once
/// What a camera calibration returned by readEurocCameraYaml or readKalibrCamchain promises
/// (mvio/io/dataset.h), and that the camera model can be made from it.
#include <cmath>

#include <mvio/io/dataset.h>

#include "fuzz_support.h"

namespace mvio::fuzz {

inline void checkCalibration(const CameraCalibration& c, const std::string& path) {
  MVIO_FUZZ_CHECK(c.source == path);
  MVIO_FUZZ_CHECK(c.model == "pinhole");
  MVIO_FUZZ_CHECK(c.distortion == "radial-tangential" || c.distortion == "equidistant");
  MVIO_FUZZ_CHECK(c.width >= 16 && c.width <= 20000 && c.height >= 16 && c.height <= 20000);
  MVIO_FUZZ_CHECK(std::isfinite(c.fx) && std::isfinite(c.fy) && c.fx > 0 && c.fy > 0);
  MVIO_FUZZ_CHECK(c.cx >= 0 && c.cy >= 0 && c.cx <= c.width && c.cy <= c.height);
  MVIO_FUZZ_CHECK(c.distortion_coefficients.size() == 4);
  for (const double d : c.distortion_coefficients) MVIO_FUZZ_CHECK(std::isfinite(d));
  MVIO_FUZZ_CHECK(isRotation(c.T_b_c.rotation().matrix()));
  MVIO_FUZZ_CHECK(c.T_b_c.translation().allFinite());
  MVIO_FUZZ_CHECK(std::isfinite(c.rate_hz) && c.rate_hz >= 0.0);
  // A calibration the reader accepts must make a camera (its constructor asserts).
  MVIO_FUZZ_CHECK(c.makeModel() != nullptr);
}

}  // namespace mvio::fuzz
