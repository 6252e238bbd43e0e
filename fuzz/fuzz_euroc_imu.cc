// readEurocImu (imu0/data.csv): bad input is an InputError; what it returns is non-empty,
// strictly increasing in time and finite (mvio/io/euroc.h).
#include <mvio/io/euroc.h>

#include "fuzz_support.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string path = mvio::fuzz::writeInput(data, size, "data.csv");
  try {
    const std::vector<mvio::ImuSample> imu = mvio::readEurocImu(path);
    MVIO_FUZZ_CHECK(!imu.empty());
    for (std::size_t k = 0; k < imu.size(); ++k) {
      MVIO_FUZZ_CHECK(imu[k].omega_b.allFinite() && imu[k].acc_b.allFinite());
      MVIO_FUZZ_CHECK(k == 0 || imu[k].t_ns > imu[k - 1].t_ns);
    }
  } catch (const mvio::InputError& e) {
    mvio::fuzz::checkNamesFile(e, path);
  }
  return 0;
}
