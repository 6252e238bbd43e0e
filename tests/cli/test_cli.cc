// The mvio command line as a user runs it: `mvio preintegrate` on an EuRoC-style folder,
// its JSON against the library, and its errors on bad input; `mvio run` on the built-in
// simulation.
#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>

#include <fmt/format.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <mvio/imu/preintegration.h>
#include <mvio/io/euroc.h>

#include "testing/run_cli.h"
#include "testing/temp_dir.h"

namespace mvio {
namespace {

using Result = testing::CliResult;
using testing::runCli;

// A small EuRoC imu0 folder: a rotating, accelerating motion at 200 Hz, with sensor.yaml.
std::string writeImuFolder(const testing::TempDir& dir, bool with_yaml = true) {
  std::string csv = "#timestamp [ns],w_x,w_y,w_z,a_x,a_y,a_z\n";
  for (int k = 0; k <= 400; ++k) {
    const double t = 0.005 * k;
    csv += fmt::format("{},{:.17g},{:.17g},{:.17g},{:.17g},{:.17g},{:.17g}\n",
                       1'000'000'000LL + 5'000'000LL * k, 0.3 * std::sin(t), -0.2, 0.5 * t,
                       0.5 * std::cos(2 * t), 0.1, 9.81 + 0.2 * t);
  }
  const std::string path = dir.write("mav0/imu0/data.csv", csv);
  if (with_yaml) {
    dir.write("mav0/imu0/sensor.yaml",
              "%YAML:1.0\nsensor_type: imu\ngyroscope_noise_density: 1.6968e-04\n"
              "gyroscope_random_walk: 1.9393e-05\naccelerometer_noise_density: 2.0000e-3\n"
              "accelerometer_random_walk: 3.0000e-3\n");
  }
  return path;
}

Mat3 mat3(const nlohmann::json& a) {
  Mat3 m;
  for (int i = 0; i < 9; ++i) m(i / 3, i % 3) = a.at(i).get<double>();
  return m;
}

TEST(CliPreintegrate, PrintsTheLibraryResultAsJson) {
  testing::TempDir dir;
  const std::string imu = writeImuFolder(dir);
  const Result r = runCli(fmt::format(
      "preintegrate --imu '{}' --from 1100000000 --to 1600000000 --bias-gyro 0.01,-0.02,0.03 "
      "--bias-acc 0.1,0.2,-0.1",
      imu));
  ASSERT_EQ(r.status, 0) << r.out;
  const auto j = nlohmann::json::parse(r.out);

  // The same computation in-process: samples 20..119 (t in [1.1 s, 1.6 s)).
  const auto s = readEurocImu(imu);
  const ImuParams params = readImuSensorYaml(*sensorYamlBeside(imu));
  PreintegratedImu pim(params, ImuBias(Vec3(0.01, -0.02, 0.03), Vec3(0.1, 0.2, -0.1)));
  for (std::size_t k = 20; k < 120; ++k) {
    pim.integrate(s[k].omega_b, s[k].acc_b, nsToSeconds(s[k + 1].t_ns - s[k].t_ns));
  }
  EXPECT_EQ(j.at("num_samples").get<int>(), 100);
  EXPECT_NEAR(j.at("dt").get<double>(), 0.5, 1e-12);
  EXPECT_LT((mat3(j.at("delta_R")) - pim.deltaR()).norm(), 1e-12);
  EXPECT_LT((mat3(j.at("J_p_bg")) - pim.J_p_bg()).norm(), 1e-12);
  EXPECT_LT((mat3(j.at("J_v_ba")) - pim.J_v_ba()).norm(), 1e-12);
  for (int i = 0; i < 3; ++i) {
    EXPECT_NEAR(j.at("delta_p").at(i).get<double>(), pim.deltaP()[i], 1e-12);
    EXPECT_NEAR(j.at("delta_v").at(i).get<double>(), pim.deltaV()[i], 1e-12);
  }
  ASSERT_EQ(j.at("covariance").size(), 81u);
  for (int i = 0; i < 81; ++i) {
    EXPECT_NEAR(j.at("covariance").at(i).get<double>(), pim.covariance()(i / 9, i % 9),
                1e-12 * pim.covariance().norm());
  }
  EXPECT_NE(j.at("gyro_noise_source").get<std::string>().find("sensor.yaml"), std::string::npos);
}

TEST(CliPreintegrate, NoiseOptionsOverrideTheYaml) {
  testing::TempDir dir;
  const std::string imu = writeImuFolder(dir, /*with_yaml=*/false);
  const Result missing =
      runCli(fmt::format("preintegrate --imu '{}' --from 0 --to 2000000000", imu));
  EXPECT_EQ(missing.status, 2);
  EXPECT_NE(missing.out.find("no sensor.yaml"), std::string::npos) << missing.out;
  const Result given = runCli(fmt::format(
      "preintegrate --imu '{}' --from 0 --to 2000000000 --gyro-noise 1e-3 --acc-noise 1e-2", imu));
  ASSERT_EQ(given.status, 0) << given.out;
  const auto j = nlohmann::json::parse(given.out);
  EXPECT_DOUBLE_EQ(j.at("gyro_noise_density").get<double>(), 1e-3);
  EXPECT_EQ(j.at("gyro_noise_source").get<std::string>(), "--gyro-noise");
  EXPECT_EQ(j.at("num_samples").get<int>(), 200);  // t in [1 s, 2 s)
}

TEST(CliPreintegrate, BadInputGivesAClearErrorAndNonzeroExit) {
  testing::TempDir dir;
  const std::string imu = writeImuFolder(dir);
  // An interval with no samples.
  Result r = runCli(fmt::format("preintegrate --imu '{}' --from 5000000000 --to 6000000000", imu));
  EXPECT_EQ(r.status, 2) << r.out;
  EXPECT_NE(r.out.find("no IMU sample in"), std::string::npos) << r.out;
  // T1 past the last sample: the last sample has no interval.
  r = runCli(fmt::format("preintegrate --imu '{}' --from 1000000000 --to 9000000000", imu));
  EXPECT_EQ(r.status, 2) << r.out;
  EXPECT_NE(r.out.find("last one"), std::string::npos) << r.out;
  // A reversed interval.
  r = runCli(fmt::format("preintegrate --imu '{}' --from 2 --to 1", imu));
  EXPECT_EQ(r.status, 2) << r.out;
  // A malformed row: the message names the file, the line and the field.
  const std::string bad = dir.write(
      "bad/imu0/data.csv", "#t,wx,wy,wz,ax,ay,az\n1000,0,0,0,0,0,9.8\n2000,0,x,0,0,0,9.8\n");
  r =
      runCli(fmt::format("preintegrate --imu '{}' --from 0 --to 2000 --gyro-noise 1e-3 "
                         "--acc-noise 1e-2",
                         bad));
  EXPECT_EQ(r.status, 2) << r.out;
  EXPECT_NE(r.out.find(bad + ":3: field 'w_y'"), std::string::npos) << r.out;
  // A missing file.
  r = runCli("preintegrate --imu /nonexistent/data.csv --from 0 --to 1");
  EXPECT_EQ(r.status, 2) << r.out;
  // A NaN bias.
  r = runCli(
      fmt::format("preintegrate --imu '{}' --from 0 --to 2000000000 --bias-gyro nan,0,0", imu));
  EXPECT_EQ(r.status, 2) << r.out;
  EXPECT_NE(r.out.find("bias"), std::string::npos) << r.out;
  // A wrong gravity option.
  r = runCli(fmt::format("preintegrate --imu '{}' --from 0 --to 2000000000 --gravity 0,0", imu));
  EXPECT_EQ(r.status, 2) << r.out;
}

TEST(CliRun, RunsTheEstimatorOnTheBuiltInSequence) {
  const Result r = runCli("run --known-association --duration 10 --quiet");
  ASSERT_EQ(r.status, 0) << r.out;
  EXPECT_NE(r.out.find("online position RMSE"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("back-end per keyframe"), std::string::npos) << r.out;
  EXPECT_EQ(r.out.find("nan"), std::string::npos) << r.out;
}

TEST(CliExperiment, PreintegrationIsConsistent) {
  // 240 intervals: the verdict's 3-sigma band on the mean NEES is +-0.8 (9%).
  const Result r = runCli("experiment preintegration --duration 120 --quiet");
  ASSERT_EQ(r.status, 0) << r.out;
  EXPECT_NE(r.out.find("consistent"), std::string::npos) << r.out;
  EXPECT_EQ(r.out.find("INCONSISTENT"), std::string::npos) << r.out;
  EXPECT_EQ(runCli("experiment").status, 2);  // a name is required
}

TEST(CliExperiment, BiasCorrectionWritesItsResults) {
  testing::TempDir dir;
  const std::string out = (dir.path() / "bc").string();
  const Result r = runCli(fmt::format("experiment bias-correction --out '{}' --directions 5", out));
  ASSERT_EQ(r.status, 0) << r.out;
  std::ifstream in(out + "/summary.json");
  ASSERT_TRUE(in.good()) << r.out;
  const auto j = nlohmann::json::parse(in);
  // The first-order correction leaves a second-order error (paper Section VIII-A4).
  EXPECT_NEAR(j.at("slope_position").get<double>(), 2.0, 0.2);
  EXPECT_NEAR(j.at("slope_rotation").get<double>(), 2.0, 0.2);
  EXPECT_EQ(j.at("bias_change").size(), 13u);
  std::ifstream svg(out + "/bias_correction.svg");
  std::string head;
  std::getline(svg, head);
  EXPECT_EQ(head.rfind("<svg", 0), 0u) << head;
  std::ifstream csv(out + "/bias_correction.csv");
  int lines = 0;
  for (std::string l; std::getline(csv, l);) ++lines;
  EXPECT_EQ(lines, 14);  // header + 13 sizes
  // Nothing half-written is left behind.
  for (const auto& e : std::filesystem::directory_iterator(out)) {
    EXPECT_EQ(e.path().string().find(".tmp-"), std::string::npos) << e.path();
  }
}

TEST(CliExperiment, MonteCarloWritesItsSummary) {
  testing::TempDir dir;
  const std::string out = (dir.path() / "mc").string();
  const Result r =
      runCli(fmt::format("experiment montecarlo --out '{}' --runs 2 --duration 4", out));
  ASSERT_EQ(r.status, 0) << r.out;
  std::ifstream in(out + "/summary.json");
  ASSERT_TRUE(in.good()) << r.out;
  const auto j = nlohmann::json::parse(in);
  EXPECT_EQ(j.at("runs").get<int>(), 2);
  ASSERT_EQ(j.at("nees_bounds").size(), 2u);
  EXPECT_LT(j.at("nees_bounds").at(0).get<double>(), j.at("nees_bounds").at(1).get<double>());
  EXPECT_EQ(j.at("nees_mean").size(), 9u);  // keyframes at 0, 0.5, ..., 4 s
  EXPECT_GT(j.at("position_rmse_m").get<double>(), 0.0);
  EXPECT_LT(j.at("position_rmse_m").get<double>(), 0.5);
  EXPECT_TRUE(j.contains("rotation_rmse_deg"));
  for (const char* f : {"/montecarlo.csv", "/nees.svg", "/errors.svg"}) {
    EXPECT_TRUE(std::filesystem::exists(out + f)) << f;
  }
  EXPECT_EQ(r.out.find("run 1/2"), std::string::npos);  // no progress line without a terminal
}

TEST(CliExperiment, BiasEstimationConvergesFromZero) {
  testing::TempDir dir;
  const std::string out = (dir.path() / "bias").string();
  const Result r = runCli(fmt::format("experiment bias --out '{}' --duration 20", out));
  ASSERT_EQ(r.status, 0) << r.out;
  std::ifstream in(out + "/summary.json");
  const auto j = nlohmann::json::parse(in);
  // The biases are estimated (and follow their random walk): over the run the error is well
  // below that of keeping the zero initial guess (measured: a third for the accelerometer).
  EXPECT_LT(j.at("accel_bias_rmse_m_s2").get<double>(),
            0.6 * j.at("zero_guess_accel_bias_rmse_m_s2").get<double>());
  EXPECT_LT(j.at("final_gyro_bias_error_rad_s").get<double>(),
            j.at("initial_gyro_bias_error_rad_s").get<double>());
  for (const char* f : {"/bias.csv", "/bias_gyro.svg", "/bias_accel.svg"}) {
    EXPECT_TRUE(std::filesystem::exists(out + f)) << f;
  }
}

TEST(CliExperiment, EulerShowsFirstOrderIntegrationAndTheBreakdownThroughGimbalLock) {
  testing::TempDir dir;
  const std::string out = (dir.path() / "eu").string();
  const Result r = runCli(fmt::format("experiment euler --out '{}' --runs 300", out));
  ASSERT_EQ(r.status, 0) << r.out;
  std::ifstream in(out + "/summary.json");
  const auto j = nlohmann::json::parse(in);
  const auto& eu = j.at("rotation_error_euler_deg");
  const auto& so3 = j.at("rotation_error_so3_deg");
  for (std::size_t i = 0; i < so3.size(); ++i) EXPECT_LT(so3.at(i).get<double>(), 1e-10);
  // 0.01 s -> 0.02 s: Euler's error doubles (first order).
  EXPECT_NEAR(eu.at(4).get<double>() / eu.at(3).get<double>(), 2.0, 0.1);
  // Through 90 degrees (index 9: 90.5) the Euler covariance fails, SO(3) does not.
  const double kl_so3 = j.at("kl_so3").at(9).get<double>();
  const double kl_euler = j.at("kl_euler").at(9).get<double>();
  EXPECT_LT(kl_so3, 0.2);
  EXPECT_TRUE(kl_euler < 0 || kl_euler > 10.0) << kl_euler;
  for (const char* f : {"/euler_kl.svg", "/euler_integration.svg", "/euler_kl.csv"}) {
    EXPECT_TRUE(std::filesystem::exists(out + f)) << f;
  }
}

TEST(CliSimulate, WritesAnEurocFolderTheReadersRoundTrip) {
  testing::TempDir dir;
  const std::string out = (dir.path() / "seq").string();
  const Result r = runCli(fmt::format("simulate --out '{}' --duration 3", out));
  ASSERT_EQ(r.status, 0) << r.out;
  const auto imu = readEurocImu(out + "/mav0/imu0/data.csv");
  EXPECT_EQ(imu.size(), 601u);  // 3 s at 200 Hz, both ends
  const ImuParams p = readImuSensorYaml(out + "/mav0/imu0/sensor.yaml");
  EXPECT_DOUBLE_EQ(p.gyro_noise_density, ImuParams::paperSimulation().gyro_noise_density);
  const auto gt = readEurocGroundTruth(out + "/mav0/state_groundtruth_estimate0/data.csv");
  ASSERT_EQ(gt.size(), imu.size());
  // The written truth is consistent with the written IMU: a 0.5 s preintegration from the
  // truth with the true bias lands on the truth (to the discretisation and noise).
  PreintegratedImu pim(p, gt[0].bias);
  for (int k = 0; k < 100; ++k) {
    pim.integrate(imu[k].omega_b, imu[k].acc_b, nsToSeconds(imu[k + 1].t_ns - imu[k].t_ns));
  }
  const NavState pred = pim.predict(NavState(gt[0].T_w_b, gt[0].v_w), gt[0].bias);
  EXPECT_LT((pred.position() - gt[100].T_w_b.translation()).norm(), 0.01);
  EXPECT_TRUE(std::filesystem::exists(out + "/mav0/cam0/observations.csv"));
  EXPECT_TRUE(std::filesystem::exists(out + "/mav0/cam0/sensor.yaml"));
  EXPECT_TRUE(std::filesystem::exists(out + "/landmarks.csv"));
}

}  // namespace
}  // namespace mvio
