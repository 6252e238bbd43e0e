// readEurocImageList (cam0/data.csv): bad input is an InputError; what it returns is
// non-empty, strictly increasing in time, and every listed image exists (mvio/io/dataset.h).
// The images are looked up among the six real EuRoC frames of tests/fixtures, so that the
// seed corpus (their data.csv) is accepted and the fuzzer starts from valid lists.
#include <filesystem>

#include <mvio/io/dataset.h>

#include "fuzz_support.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string path = mvio::fuzz::writeInput(data, size, "data.csv");
  try {
    const std::vector<mvio::ImageEntry> images =
        mvio::readEurocImageList(path, MVIO_FUZZ_IMAGE_FOLDER);
    MVIO_FUZZ_CHECK(!images.empty());
    for (std::size_t k = 0; k < images.size(); ++k) {
      MVIO_FUZZ_CHECK(k == 0 || images[k].t_ns > images[k - 1].t_ns);
      std::error_code ec;
      MVIO_FUZZ_CHECK(std::filesystem::is_regular_file(images[k].path, ec));
    }
  } catch (const mvio::InputError& e) {
    mvio::fuzz::checkNamesFile(e, path);
  }
  return 0;
}
