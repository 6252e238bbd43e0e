// readEurocGroundTruth (state_groundtruth_estimate0/data.csv): bad input is an InputError;
// what it returns is non-empty, strictly increasing in time, finite, with proper rotations
// (the quaternions are normalised, mvio/io/euroc.h).
#include <mvio/io/euroc.h>

#include "fuzz_support.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string path = mvio::fuzz::writeInput(data, size, "data.csv");
  try {
    const std::vector<mvio::GroundTruthState> gt = mvio::readEurocGroundTruth(path);
    MVIO_FUZZ_CHECK(!gt.empty());
    for (std::size_t k = 0; k < gt.size(); ++k) {
      const mvio::GroundTruthState& g = gt[k];
      MVIO_FUZZ_CHECK(k == 0 || g.t_ns > gt[k - 1].t_ns);
      MVIO_FUZZ_CHECK(mvio::fuzz::isRotation(g.T_w_b.rotation().matrix()));
      MVIO_FUZZ_CHECK(g.T_w_b.translation().allFinite() && g.v_w.allFinite());
      MVIO_FUZZ_CHECK(g.bias.gyro().allFinite() && g.bias.acc().allFinite());
    }
  } catch (const mvio::InputError& e) {
    mvio::fuzz::checkNamesFile(e, path);
  }
  return 0;
}
