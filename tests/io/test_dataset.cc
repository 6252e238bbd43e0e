// Recording folders (EuRoC / ASL and TUM-VI) on the fixtures the project keeps, and every kind
// of bad input the issue lists, each with an error naming the file, the line and the field.
#include <filesystem>
#include <fstream>
#include <sstream>

#include <gtest/gtest.h>

#include <mvio/core/error.h>
#include <mvio/io/dataset.h>

#include "testing/temp_dir.h"

namespace mvio {
namespace {
namespace fs = std::filesystem;

const std::string kEuroc = std::string(MVIO_FIXTURES_DIR) + "/euroc_mini";
const std::string kTumvi = std::string(MVIO_FIXTURES_DIR) + "/tumvi_mini";

TEST(Dataset, OpensTheEurocFixture) {
  const Dataset d = openDataset(kEuroc);
  EXPECT_EQ(d.format, "euroc");
  EXPECT_EQ(d.imu.size(), 75u);
  EXPECT_TRUE(d.imu_gaps.empty());
  ASSERT_TRUE(d.imu_noise.has_value());
  EXPECT_DOUBLE_EQ(d.imu_noise->gyro_noise_density, 1.6968e-04);
  EXPECT_DOUBLE_EQ(d.imu_noise->accel_random_walk, 3.0e-3);
  ASSERT_EQ(d.images.size(), 6u);
  EXPECT_EQ(d.images.front().t_ns, 1403638538577829376);
  EXPECT_TRUE(fs::is_regular_file(d.images.back().path));
  ASSERT_TRUE(d.camera.has_value());
  const CameraCalibration& c = *d.camera;
  EXPECT_EQ(c.width, 752);
  EXPECT_EQ(c.height, 480);
  EXPECT_DOUBLE_EQ(c.fx, 458.654);
  EXPECT_DOUBLE_EQ(c.cy, 248.375);
  EXPECT_EQ(c.distortion, "radial-tangential");
  EXPECT_DOUBLE_EQ(c.distortion_coefficients[0], -0.28340811);
  EXPECT_DOUBLE_EQ(c.rate_hz, 20.0);
  // T_BS is camera to body: its translation is the camera centre in the body frame.
  EXPECT_NEAR(c.T_b_c.translation().x(), -0.0216401454975, 1e-12);
  EXPECT_NEAR(c.T_b_c.rotation().matrix()(0, 1), -0.999880929698, 1e-6);
  const auto model = c.makeModel();
  EXPECT_EQ(model->name(), "pinhole-radtan");
  EXPECT_EQ(d.ground_truth.size(), 75u);
  EXPECT_TRUE(d.ground_truth_has_velocity);
  EXPECT_GT(d.durationSeconds(), 0.3);
}

TEST(Dataset, OpensTheTumviFixtureWithKalibrCalibration) {
  const Dataset d = openDataset(kTumvi);
  EXPECT_EQ(d.format, "tumvi");
  EXPECT_EQ(d.imu.size(), 60u);
  ASSERT_TRUE(d.imu_noise.has_value());
  EXPECT_DOUBLE_EQ(d.imu_noise->gyro_noise_density, 0.00016);
  EXPECT_DOUBLE_EQ(d.imu_noise->accel_random_walk, 0.00086);
  EXPECT_TRUE(d.images.empty());
  ASSERT_TRUE(d.camera.has_value());
  EXPECT_EQ(d.camera->distortion, "equidistant");
  EXPECT_EQ(d.camera->width, 512);
  EXPECT_EQ(d.camera->makeModel()->name(), "equidistant");
  // Kalibr's T_cam_imu is T_c_b; T_b_c is its inverse: T_c_b * T_b_c = I.
  Mat3 R_c_b;
  R_c_b << -0.9995250378696743, 0.029615343885863205, -0.008522328211654736, 0.0075019185074052044,
      -0.03439736061393144, -0.9993800792498829, -0.02989013031643309, -0.998969345370175,
      0.03415885127385616;
  const Vec3 p_c_b(0.04727988224914392, -0.047443232143367084, -0.0681999605066297);
  const Pose3 T_c_b(SO3::projected(R_c_b), p_c_b);
  const Pose3 I = T_c_b * d.camera->T_b_c;
  EXPECT_LT(I.translation().norm(), 1e-9);
  EXPECT_LT((I.rotation().matrix() - Mat3::Identity()).norm(), 1e-6);
  EXPECT_EQ(d.ground_truth.size(), 40u);
  EXPECT_FALSE(d.ground_truth_has_velocity);
}

/// A writable copy of a fixture, so a test can break one file.
struct Copy {
  testing::TempDir dir;
  std::string root;
  explicit Copy(const std::string& fixture) {
    root = (dir.path() / "ds").string();
    fs::copy(fixture, root, fs::copy_options::recursive);
    for (const auto& e : fs::recursive_directory_iterator(root)) {
      fs::permissions(e.path(), fs::perms::owner_write, fs::perm_options::add);
    }
  }
  std::string read(const std::string& rel) const {
    std::ifstream in(root + "/" + rel);
    std::stringstream s;
    s << in.rdbuf();
    return s.str();
  }
  void write(const std::string& rel, const std::string& content) const {
    std::ofstream(root + "/" + rel, std::ios::trunc) << content;
  }
  /// Replaces the first occurrence of `from` in a file.
  void replace(const std::string& rel, const std::string& from, const std::string& to) const {
    std::string s = read(rel);
    const auto at = s.find(from);
    ASSERT_NE(at, std::string::npos) << from;
    s.replace(at, from.size(), to);
    write(rel, s);
  }
  /// Line n (1-based) of a file.
  std::string line(const std::string& rel, int n) const {
    std::istringstream s(read(rel));
    std::string l;
    for (int i = 0; i < n; ++i) std::getline(s, l);
    return l;
  }
};

void expectError(const std::string& root, const std::string& file_part, std::size_t line,
                 const std::string& field, const std::string& phrase,
                 const DatasetOptions& o = {}) {
  try {
    openDataset(root, o);
    FAIL() << "accepted; expected: " << phrase;
  } catch (const InputError& e) {
    const std::string msg = e.what();
    EXPECT_NE(e.source().find(file_part), std::string::npos) << msg;
    EXPECT_EQ(e.line(), line) << msg;
    EXPECT_EQ(e.field(), field) << msg;
    EXPECT_NE(msg.find(phrase), std::string::npos) << msg;
  }
}

TEST(DatasetBadInput, MissingFolderOrImu) {
  expectError("/nonexistent/mvio/dataset", "/nonexistent/mvio/dataset", 0, "", "no such dataset");
  Copy c(kEuroc);
  fs::remove(c.root + "/mav0/imu0/data.csv");
  expectError(c.root, "imu0/data.csv", 0, "", "missing IMU file");
}

TEST(DatasetBadInput, ImageListedButAbsent) {
  Copy c(kEuroc);
  const std::string row = c.line("mav0/cam0/data.csv", 4);  // the third image
  fs::remove(c.root + "/mav0/cam0/data/" + row.substr(row.find(',') + 1));
  expectError(c.root, "cam0/data.csv", 4, "filename", "listed but absent");
}

TEST(DatasetBadInput, ImageTimestampsDuplicatedOrBackwards) {
  {
    Copy c(kEuroc);
    const std::string r2 = c.line("mav0/cam0/data.csv", 2), r3 = c.line("mav0/cam0/data.csv", 3);
    c.replace("mav0/cam0/data.csv", r3, r2.substr(0, r2.find(',')) + r3.substr(r3.find(',')));
    expectError(c.root, "cam0/data.csv", 3, "timestamp", "duplicated");
  }
  {
    Copy c(kEuroc);
    const std::string r2 = c.line("mav0/cam0/data.csv", 2), r3 = c.line("mav0/cam0/data.csv", 3);
    c.replace("mav0/cam0/data.csv", r2 + "\n" + r3, r3 + "\n" + r2);
    expectError(c.root, "cam0/data.csv", 3, "timestamp", "goes backwards");
  }
}

TEST(DatasetBadInput, TruncatedOrNonFiniteRows) {
  {
    Copy c(kEuroc);
    const std::string r = c.line("mav0/imu0/data.csv", 10);
    c.replace("mav0/imu0/data.csv", r, r.substr(0, r.rfind(',')));
    expectError(c.root, "imu0/data.csv", 10, "", "truncated");
  }
  {
    Copy c(kEuroc);
    const std::string r = c.line("mav0/state_groundtruth_estimate0/data.csv", 7);
    const auto comma = r.find(',', r.find(',') + 1);  // after p_x
    c.replace("mav0/state_groundtruth_estimate0/data.csv", r,
              r.substr(0, comma + 1) + "nan" + r.substr(r.find(',', comma + 1)));
    expectError(c.root, "state_groundtruth_estimate0/data.csv", 7, "p_y", "non-finite");
  }
}

TEST(DatasetBadInput, CalibrationYaml) {
  {
    Copy c(kEuroc);
    c.replace("mav0/cam0/sensor.yaml", "intrinsics:", "intrinsix:");
    expectError(c.root, "cam0/sensor.yaml", 0, "intrinsics", "missing key");
  }
  {
    Copy c(kEuroc);
    c.replace("mav0/cam0/sensor.yaml", "resolution: [752, 480]", "resolution: [752, 480");
    expectError(c.root, "cam0/sensor.yaml", 17, "", "not valid YAML");  // at the next line
  }
  {
    Copy c(kEuroc);
    c.replace("mav0/cam0/sensor.yaml", "0.0148655429818, -0.999880929698", "0.5, -0.999880929698");
    expectError(c.root, "cam0/sensor.yaml", 7, "T_BS", "not a rotation");
  }
  {
    Copy c(kEuroc);
    c.replace("mav0/cam0/sensor.yaml", "distortion_model: radial-tangential",
              "distortion_model: fov");
    expectError(c.root, "cam0/sensor.yaml", 19, "distortion_model", "'fov'");
  }
  {
    Copy c(kEuroc);
    c.replace("mav0/imu0/sensor.yaml", "gyroscope_noise_density: 1.6968e-04",
              "gyroscope_noise_density: -1");
    expectError(c.root, "imu0/sensor.yaml", 17, "gyroscope_noise_density", "positive");
  }
  {
    Copy c(kTumvi);
    c.replace("calib/kalibr_imucam_chain.yaml", "T_cam_imu:", "T_imu_cam:");
    expectError(c.root, "kalibr_imucam_chain.yaml", 0, "T_cam_imu",
                "in the map starting at line 4");
  }
}

TEST(DatasetImuGaps, RefusedOrBridgedAsTheOptionSays) {
  Copy c(kEuroc);
  // Drop rows 20..39 (0.1 s) of the IMU file.
  std::istringstream in(c.read("mav0/imu0/data.csv"));
  std::string out, l, after;
  for (int n = 1; std::getline(in, l); ++n) {
    if (n >= 20 && n < 40) continue;
    if (n == 40) after = l;
    out += l + "\n";
  }
  c.write("mav0/imu0/data.csv", out);
  DatasetOptions refuse;
  refuse.imu_gap_policy = ImuGapPolicy::kRefuse;
  expectError(c.root, "imu0/data.csv", 20, "timestamp", "IMU gap of 0.105 s", refuse);
  const Dataset d = openDataset(c.root);  // bridge is the default
  ASSERT_EQ(d.imu_gaps.size(), 1u);
  EXPECT_NEAR(d.imu_gaps[0].seconds(), 0.105, 1e-3);
  EXPECT_EQ(d.imu_gaps[0].line, 20u);
  EXPECT_EQ(std::to_string(d.imu_gaps[0].to_ns), after.substr(0, after.find(',')));
}

}  // namespace
}  // namespace mvio
