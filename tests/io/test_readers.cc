// EuRoC readers: valid files, and every kind of bad input with an error that names the file,
// the line and the field.
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>

#include <gtest/gtest.h>

#include <mvio/core/error.h>
#include <mvio/io/euroc.h>
#include <mvio/io/output.h>

#include "testing/temp_dir.h"

namespace mvio {
namespace {

const char* kImuHeader =
    "#timestamp [ns],w_RS_S_x [rad s^-1],w_RS_S_y [rad s^-1],w_RS_S_z [rad s^-1],"
    "a_RS_S_x [m s^-2],a_RS_S_y [m s^-2],a_RS_S_z [m s^-2]\n";

TEST(EurocImu, ReadsRowsWithSpacesAndCrlf) {
  testing::TempDir dir;
  const std::string f = dir.write("imu0/data.csv", std::string(kImuHeader) +
                                                       "1000,0.1,0.2,0.3,1,2,3\r\n"
                                                       "2000, -0.1 ,0.25,0.35,1.5,2.5,3.5\n"
                                                       "\n"
                                                       "3000,1e-3,0,0,0,0,9.81\n");
  const auto s = readEurocImu(f);
  ASSERT_EQ(s.size(), 3u);
  EXPECT_EQ(s[1].t_ns, 2000);
  EXPECT_DOUBLE_EQ(s[1].omega_b.x(), -0.1);
  EXPECT_DOUBLE_EQ(s[1].acc_b.z(), 3.5);
  EXPECT_DOUBLE_EQ(s[2].omega_b.x(), 1e-3);
}

struct BadCase {
  const char* name;
  std::string rows;
  std::size_t line;    // expected line in the message
  const char* field;   // expected field name ("" for a row-level problem)
  const char* phrase;  // expected words
};

void PrintTo(const BadCase& c, std::ostream* os) { *os << c.name; }

class EurocImuBadInput : public ::testing::TestWithParam<BadCase> {};

TEST_P(EurocImuBadInput, IsRefusedWithFileLineAndField) {
  const BadCase& c = GetParam();
  testing::TempDir dir;
  const std::string f = dir.write("data.csv", std::string(kImuHeader) + c.rows);
  try {
    readEurocImu(f);
    FAIL() << "accepted: " << c.name;
  } catch (const InputError& e) {
    const std::string msg = e.what();
    EXPECT_EQ(e.source(), f) << msg;
    EXPECT_EQ(e.line(), c.line) << msg;
    EXPECT_EQ(e.field(), c.field) << msg;
    EXPECT_NE(msg.find(c.phrase), std::string::npos) << msg;
    EXPECT_NE(msg.find(f + ":" + std::to_string(c.line)), std::string::npos) << msg;
  }
}

INSTANTIATE_TEST_SUITE_P(
    Cases, EurocImuBadInput,
    ::testing::Values(
        BadCase{"nan", "1000,0.1,0.2,0.3,1,2,3\n2000,nan,0.2,0.3,1,2,3\n", 3, "w_x", "non-finite"},
        BadCase{"inf", "1000,0.1,0.2,0.3,1,2,inf\n", 2, "a_z", "non-finite"},
        BadCase{"text", "1000,0.1,abc,0.3,1,2,3\n", 2, "w_y", "not a number"},
        BadCase{"truncated", "1000,0.1,0.2,0.3,1,2,3\n2000,0.1,0.2\n", 3, "", "truncated"},
        BadCase{"too many", "1000,0.1,0.2,0.3,1,2,3,4\n", 2, "", "expected 7"},
        BadCase{"empty field", "1000,0.1,,0.3,1,2,3\n", 2, "w_y", "empty"},
        BadCase{"backwards", "2000,0,0,0,0,0,9.8\n1000,0,0,0,0,0,9.8\n", 3, "timestamp",
                "goes backwards"},
        BadCase{"duplicate", "2000,0,0,0,0,0,9.8\n2000,0,0,0,0,0,9.8\n", 3, "timestamp",
                "duplicate"},
        BadCase{"float timestamp", "1000.5,0,0,0,0,0,9.8\n", 2, "timestamp", "not an integer"},
        BadCase{"trailing garbage", "1000,0.1x,0,0,0,0,9.8\n", 2, "w_x", "not a number"}),
    [](const auto& param_info) {
      std::string n = param_info.param.name;
      for (char& ch : n) ch = std::isalnum(static_cast<unsigned char>(ch)) ? ch : '_';
      return n;
    });

TEST(EurocImu, MissingAndEmptyFiles) {
  testing::TempDir dir;
  try {
    readEurocImu((dir.path() / "nope.csv").string());
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("cannot open"), std::string::npos);
  }
  const std::string empty = dir.write("empty.csv", kImuHeader);
  EXPECT_THROW(readEurocImu(empty), InputError);
}

TEST(EurocGroundTruth, ReadsStatesAndChecksQuaternions) {
  testing::TempDir dir;
  const std::string good = dir.write(
      "gt.csv",
      "#timestamp, p_RS_R_x [m], p_RS_R_y [m], p_RS_R_z [m], q_RS_w [], q_RS_x [], q_RS_y [], "
      "q_RS_z [], v_RS_R_x, v_RS_R_y, v_RS_R_z, b_w_x, b_w_y, b_w_z, b_a_x, b_a_y, b_a_z\n"
      "1000,1,2,3,0.7071068,0,0,0.7071068,0.1,0.2,0.3,0.01,0.02,0.03,0.1,0.2,0.3\n");
  const auto gt = readEurocGroundTruth(good);
  ASSERT_EQ(gt.size(), 1u);
  EXPECT_LT((gt[0].T_w_b.rotation().matrix() * Vec3::UnitX() - Vec3::UnitY()).norm(), 1e-6);
  EXPECT_DOUBLE_EQ(gt[0].v_w.y(), 0.2);
  EXPECT_DOUBLE_EQ(gt[0].bias.acc().z(), 0.3);
  const std::string bad =
      dir.write("bad.csv", "1000,1,2,3,0.5,0,0,0.5,0.1,0.2,0.3,0.01,0.02,0.03,0.1,0.2,0.3\n");
  try {
    readEurocGroundTruth(bad);
    FAIL();
  } catch (const InputError& e) {
    EXPECT_EQ(e.line(), 1u);
    EXPECT_EQ(e.field(), "q_w");
  }
}

TEST(EurocGroundTruth, MalformedRowsNameLineAndField) {
  testing::TempDir dir;
  const std::string good = "1000,1,2,3,1,0,0,0,0.1,0.2,0.3,0.01,0.02,0.03,0.1,0.2,0.3\n";
  const std::string truncated = dir.write("t.csv", good + "2000,1,2,3,1,0,0,0,0.1\n");
  try {
    readEurocGroundTruth(truncated);
    FAIL();
  } catch (const InputError& e) {
    EXPECT_EQ(e.line(), 2u);
    EXPECT_NE(std::string(e.what()).find("expected 17"), std::string::npos) << e.what();
  }
  const std::string nan = dir.write("n.csv", good + "2000,1,2,3,1,0,0,0,0.1,nan,0.3,0,0,0,0,0,0\n");
  try {
    readEurocGroundTruth(nan);
    FAIL();
  } catch (const InputError& e) {
    EXPECT_EQ(e.line(), 2u);
    EXPECT_EQ(e.field(), "v_y");
  }
  const std::string back = dir.write("b.csv", good + good);
  try {
    readEurocGroundTruth(back);
    FAIL();
  } catch (const InputError& e) {
    EXPECT_EQ(e.field(), "timestamp");
  }
}

TEST(ImuSensorYaml, ReadsEurocFileWithItsOpenCvDirective) {
  testing::TempDir dir;
  const std::string f = dir.write("sensor.yaml",
                                  "%YAML:1.0\nsensor_type: imu\nrate_hz: 200\n"
                                  "gyroscope_noise_density: 1.6968e-04\n"
                                  "gyroscope_random_walk: 1.9393e-05\n"
                                  "accelerometer_noise_density: 2.0000e-3\n"
                                  "accelerometer_random_walk: 3.0000e-3\n");
  const ImuParams p = readImuSensorYaml(f);
  EXPECT_DOUBLE_EQ(p.gyro_noise_density, 1.6968e-4);
  EXPECT_DOUBLE_EQ(p.accel_random_walk, 3e-3);
  EXPECT_TRUE(p.validate(nullptr));
}

TEST(ImuSensorYaml, MissingOrBadKeysNameTheKey) {
  testing::TempDir dir;
  const std::string missing = dir.write("a.yaml",
                                        "gyroscope_noise_density: 1e-4\n"
                                        "gyroscope_random_walk: 1e-5\n"
                                        "accelerometer_noise_density: 2e-3\n");
  try {
    readImuSensorYaml(missing);
    FAIL();
  } catch (const InputError& e) {
    EXPECT_EQ(e.field(), "accelerometer_random_walk");
  }
  const std::string negative = dir.write("b.yaml",
                                         "gyroscope_noise_density: 1e-4\n"
                                         "gyroscope_random_walk: 1e-5\n"
                                         "accelerometer_noise_density: -2e-3\n"
                                         "accelerometer_random_walk: 3e-3\n");
  try {
    readImuSensorYaml(negative);
    FAIL();
  } catch (const InputError& e) {
    EXPECT_EQ(e.field(), "accelerometer_noise_density");
    EXPECT_EQ(e.line(), 3u);
  }
  const std::string text = dir.write("c.yaml", "gyroscope_noise_density: [1, 2\n");
  EXPECT_THROW(readImuSensorYaml(text), InputError);
  const std::string scalar = dir.write("e.yaml", "just a string\n");
  try {
    readImuSensorYaml(scalar);
    FAIL();
  } catch (const InputError& e) {
    EXPECT_EQ(e.source(), scalar);
  }
  const std::string word = dir.write("d.yaml",
                                     "gyroscope_noise_density: lots\n"
                                     "gyroscope_random_walk: 1e-5\n"
                                     "accelerometer_noise_density: 2e-3\n"
                                     "accelerometer_random_walk: 3e-3\n");
  try {
    readImuSensorYaml(word);
    FAIL();
  } catch (const InputError& e) {
    EXPECT_EQ(e.field(), "gyroscope_noise_density");
    EXPECT_NE(std::string(e.what()).find("not a number"), std::string::npos);
  }
}

TEST(Output, AtomicWriteReplacesTheWholeFileAndLeavesNoTemporary) {
  testing::TempDir dir;
  const std::string f = (dir.path() / "sub" / "out.txt").string();
  writeFileAtomically(f, std::string(10000, 'a'));
  writeFileAtomically(f, "short\n");
  std::ifstream in(f);
  std::stringstream ss;
  ss << in.rdbuf();
  EXPECT_EQ(ss.str(), "short\n");
  int files = 0;
  for (const auto& e : std::filesystem::directory_iterator(dir.path() / "sub")) {
    (void)e;
    ++files;
  }
  EXPECT_EQ(files, 1);
  // An unwritable target is an InputError naming it, not a crash.
  EXPECT_THROW(writeFileAtomically("/proc/mvio-cannot-write/x.txt", "x"), InputError);
}

TEST(Output, SvgPlotSkipsPointsALogAxisCannotShow) {
  PlotOptions o;
  o.log_y = true;
  const std::string svg = svgLinePlot({{"a", {1, 2, 3}, {1.0, -1.0, std::nan("")}, false, -1}}, o);
  EXPECT_EQ(svg.rfind("<svg", 0), 0u);
  EXPECT_NE(svg.find("</svg>"), std::string::npos);
  EXPECT_EQ(svg.find("nan"), std::string::npos);
  // One plotted point only (the other two are not positive / not finite).
  const auto at = svg.find("points=\"");
  ASSERT_NE(at, std::string::npos);
  const std::string pts = svg.substr(at + 8, svg.find('"', at + 8) - at - 8);
  EXPECT_EQ(std::count(pts.begin(), pts.end(), ','), 1) << pts;
}

}  // namespace
}  // namespace mvio
