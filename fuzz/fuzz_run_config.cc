// loadRunConfig (the `--config FILE` YAML, mvio/pipeline/config.h): bad input is an
// InputError. An accepted configuration, printed by formatRunConfig, must load again without
// error and print the same (the header promises the printout is a valid configuration file,
// and `mvio run --print-config` relies on it).
#include <cstdio>

#include <mvio/pipeline/config.h>

#include "fuzz_support.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string path = mvio::fuzz::writeInput(data, size, "config.yaml");
  mvio::RunConfig config;
  try {
    config = mvio::loadRunConfig(path);
  } catch (const mvio::InputError& e) {
    mvio::fuzz::checkNamesFile(e, path);
    return 0;
  }
  const std::string printed = mvio::formatRunConfig(config);
  const std::string again = mvio::fuzz::writeInput(
      reinterpret_cast<const std::uint8_t*>(printed.data()), printed.size(), "printed.yaml");
  std::string reprinted;
  try {
    reprinted = mvio::formatRunConfig(mvio::loadRunConfig(again));
  } catch (const mvio::InputError& e) {
    std::fprintf(stderr, "fuzz: the printed configuration does not load: %s\n", e.what());
    __builtin_trap();
  }
  MVIO_FUZZ_CHECK(reprinted == printed);
  return 0;
}
