// The inputs the fuzzers (fuzz/, scripts/fuzz.sh) found to break a reader, and hand-made
// nasty ones, kept under tests/fixtures/fuzz_regressions/<target>/: each reader must read
// every file of its folder or refuse it with an InputError naming the file. Anything else
// (another exception, a sanitizer report, a crash) is the bug coming back.
#include <algorithm>
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include <mvio/core/error.h>
#include <mvio/io/dataset.h>
#include <mvio/io/euroc.h>
#include <mvio/io/trajectory_io.h>
#include <mvio/pipeline/config.h>

namespace mvio {
namespace {

namespace fs = std::filesystem;

struct FuzzedReader {
  const char* target;  // the fuzz target, and the folder of its inputs
  std::function<void(const std::string& path)> read;
};

void PrintTo(const FuzzedReader& r, std::ostream* os) { *os << r.target; }

const FuzzedReader kReaders[] = {
    {"fuzz_euroc_imu", [](const std::string& f) { readEurocImu(f); }},
    {"fuzz_euroc_ground_truth", [](const std::string& f) { readEurocGroundTruth(f); }},
    // As in the fuzz target: the images are looked up among the fixture's real frames.
    {"fuzz_euroc_image_list",
     [](const std::string& f) {
       readEurocImageList(f, MVIO_FIXTURES_DIR "/euroc_mini/mav0/cam0/data");
     }},
    {"fuzz_euroc_camera_yaml", [](const std::string& f) { readEurocCameraYaml(f); }},
    {"fuzz_kalibr_camchain", [](const std::string& f) { readKalibrCamchain(f); }},
    {"fuzz_imu_yaml", [](const std::string& f) { readImuSensorYaml(f); }},
    {"fuzz_trajectory", [](const std::string& f) { readTrajectoryAuto(f); }},
    {"fuzz_run_config", [](const std::string& f) { loadRunConfig(f); }},
};

class FuzzRegressions : public ::testing::TestWithParam<FuzzedReader> {};

TEST_P(FuzzRegressions, EveryInputIsReadOrRefusedWithAnInputError) {
  const fs::path folder = fs::path(MVIO_FIXTURES_DIR) / "fuzz_regressions" / GetParam().target;
  ASSERT_TRUE(fs::is_directory(folder)) << folder;
  std::vector<fs::path> inputs;
  for (const auto& e : fs::directory_iterator(folder)) {
    if (e.is_regular_file()) inputs.push_back(e.path());
  }
  std::sort(inputs.begin(), inputs.end());
  ASSERT_FALSE(inputs.empty()) << folder;
  for (const fs::path& input : inputs) {
    SCOPED_TRACE(input.filename().string());
    try {
      GetParam().read(input.string());
    } catch (const InputError& e) {
      EXPECT_EQ(e.source(), input.string()) << e.what();
    }
  }
}

INSTANTIATE_TEST_SUITE_P(Readers, FuzzRegressions, ::testing::ValuesIn(kReaders),
                         [](const ::testing::TestParamInfo<FuzzedReader>& p) {
                           return std::string(p.param.target);
                         });

}  // namespace
}  // namespace mvio
