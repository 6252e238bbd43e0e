// `mvio run` as a user runs it: --print-config, --config, --out with its trajectories,
// metrics.json (reproduced by `mvio eval` on the written files) and report.html, which must
// load in headless Chromium without errors and draw its plots; a run stopped by SIGINT or
// SIGTERM, which must still write whole, consistent files for the part it processed.
#include <signal.h>

#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <thread>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <mvio/io/trajectory_io.h>

#include "testing/run_cli.h"
#include "testing/temp_dir.h"

namespace mvio {
namespace {
namespace fs = std::filesystem;
using testing::runCli;

using testing::slurp;

TEST(CliRunConfig, PrintConfigIsAValidConfigurationFile) {
  const auto printed = runCli("run --print-config");
  ASSERT_EQ(printed.status, 0) << printed.out;
  EXPECT_NE(printed.out.find("pixel_sigma: 1"), std::string::npos) << printed.out;
  EXPECT_NE(printed.out.find("[m/s^2/sqrt(Hz)]"), std::string::npos) << printed.out;
  testing::TempDir dir;
  const std::string cfg = dir.write("c.yaml", printed.out);
  const auto again = runCli(fmt::format("run --config '{}' --print-config", cfg));
  ASSERT_EQ(again.status, 0) << again.out;
  EXPECT_EQ(again.out, printed.out);
  // A value set in the file is in force.
  const std::string changed = dir.write("d.yaml", "vision:\n  max_reprojection_error_px: 4\n");
  const auto d = runCli(fmt::format("run --config '{}' --print-config", changed));
  EXPECT_NE(d.out.find("max_reprojection_error_px: 4 "), std::string::npos) << d.out;
}

TEST(CliRunConfig, UnknownKeyExitsTwoNamingFileLineAndKey) {
  testing::TempDir dir;
  const std::string cfg = dir.write("c.yaml", "vision:\n  pixel_sigma: 1\n  pixle_sigma: 2\n");
  const auto r = runCli(fmt::format("run --config '{}'", cfg));
  EXPECT_EQ(r.status, 2) << r.out;
  EXPECT_NE(r.out.find(cfg + ":3: field 'vision.pixle_sigma': unknown key"), std::string::npos)
      << r.out;
}

TEST(CliRunOut, WritesTrajectoriesMetricsAndAReportThatLoads) {
  testing::TempDir dir;
  const fs::path out = dir.path() / "run";
  const auto r =
      runCli(fmt::format("run --known-association --duration 12 --quiet --out '{}'", out.string()));
  ASSERT_EQ(r.status, 0) << r.out;
  for (const char* f :
       {"trajectory.tum", "states.csv", "trajectory_smoothed.tum", "states_smoothed.csv",
        "groundtruth.csv", "config.yaml", "metrics.json", "report.html"}) {
    EXPECT_TRUE(fs::is_regular_file(out / f)) << f;
  }
  for (const auto& e : fs::directory_iterator(out)) {
    EXPECT_EQ(e.path().string().find(".tmp-"), std::string::npos) << "left over: " << e.path();
  }
  const nlohmann::json m = nlohmann::json::parse(slurp(out / "metrics.json"));
  for (const char* k : {"ate_rmse_m", "alignment", "rpe", "duration_s", "distance_m",
                        "frontend_ms_median", "backend_ms_median"}) {
    EXPECT_TRUE(m.contains(k)) << k;
  }
  EXPECT_EQ(m["alignment"], "se3");
  EXPECT_EQ(m["interrupted"], false);
  const double ate = m["ate_rmse_m"].get<double>();
  EXPECT_GT(ate, 0.0);
  EXPECT_LT(ate, 0.5);  // 12 s, about 18 m: a few cm to decimetres
  EXPECT_GT(m["distance_m"].get<double>(), 10.0);
  EXPECT_GT(m["backend_ms_median"].get<double>(), 0.0);
  EXPECT_TRUE(m["frontend_ms_median"].is_null());  // known data association

  // The written trajectory holds every keyframe with its covariance.
  const Trajectory states = readFullStateCsv((out / "states.csv").string());
  EXPECT_EQ(states.size(), m["states"].get<std::size_t>());
  ASSERT_TRUE(states.front().pose_covariance.has_value());

  // mvio eval on the written files reproduces the metrics.
  const auto ev = runCli(fmt::format(
      "eval --est '{}' --gt '{}' --align se3 --json '{}'", (out / "states.csv").string(),
      (out / "groundtruth.csv").string(), (dir.path() / "eval.json").string()));
  ASSERT_EQ(ev.status, 0) << ev.out;
  const nlohmann::json e = nlohmann::json::parse(slurp(dir.path() / "eval.json"));
  EXPECT_NEAR(e["ate_rmse_m"].get<double>(), ate, 1e-9);

  // report.html: self-contained, and in a headless browser it draws all its plots.
  const std::string html = slurp(out / "report.html");
  EXPECT_EQ(html.find("http://"), html.find("http://www.w3.org/2000/svg"));  // SVG namespace only
  EXPECT_EQ(html.find("https://"), std::string::npos);
  EXPECT_EQ(html.find(" src="), std::string::npos);
  if (!fs::exists("/usr/bin/chromium")) {
    GTEST_SKIP() << "chromium is not installed (scripts/setup.sh installs it): report.html not "
                    "checked in a browser";
  }
  const auto dom = testing::runShell(
      fmt::format("timeout 120 /usr/bin/chromium --headless --no-sandbox --disable-gpu "
                  "--user-data-dir='{}' --dump-dom 'file://{}' 2>/dev/null",
                  (dir.path() / "chromium-profile").string(), (out / "report.html").string()));
  ASSERT_EQ(dom.status, 0) << dom.out;
  EXPECT_NE(dom.out.find("data-errors=\"0\""), std::string::npos) << dom.out.substr(0, 400);
  // Top view, height, position error, rotation error, timing.
  EXPECT_NE(dom.out.find("data-plots=\"5\""), std::string::npos) << dom.out.substr(0, 400);
}

/// Every line of a TUM file: 8 numbers, times strictly increasing; returns the times.
std::vector<double> checkTumLines(const fs::path& p) {
  std::vector<double> times;
  std::istringstream lines(slurp(p));
  std::string line;
  int n = 0;
  while (std::getline(lines, line)) {
    ++n;
    if (line.empty() || line[0] == '#') continue;
    std::istringstream fields(line);
    std::vector<double> v;
    double x = 0.0;
    while (fields >> x) v.push_back(x);
    EXPECT_TRUE(fields.eof()) << p << ":" << n << ": not a number in '" << line << "'";
    EXPECT_EQ(v.size(), 8u) << p << ":" << n << ": '" << line << "'";
    if (v.empty()) continue;
    for (double d : v) EXPECT_TRUE(std::isfinite(d)) << p << ":" << n;
    if (!times.empty()) {
      EXPECT_GT(v[0], times.back()) << p << ":" << n;
    }
    times.push_back(v[0]);
  }
  return times;
}

void expectNoTemporaryFiles(const fs::path& out) {
  for (const auto& e : fs::directory_iterator(out)) {
    EXPECT_EQ(e.path().string().find(".tmp-"), std::string::npos) << "left over: " << e.path();
  }
}

// The default run (30 s rendered, about 30 s of wall time here) stopped by SIGINT a second
// after it has initialised: exit 130, a message, and every file whole and consistent with the
// part processed.
TEST(CliRunInterrupt, SigintStopsTheRenderedRunAndWritesWhatWasProcessed) {
  testing::TempDir dir;
  const fs::path out = dir.path() / "run";
  testing::CliProcess p({"run", "--out", out.string()}, (dir.path() / "stdout").string(),
                        (dir.path() / "stderr").string());
  ASSERT_TRUE(p.started());
  ASSERT_TRUE(p.waitForOutput(": initialised", std::chrono::seconds(30))) << p.out() << p.err();
  // Some frames after initialisation (about 20 a second here, fewer on a loaded machine;
  // under the sanitizers a few a second, hence the scale).
  std::this_thread::sleep_for(std::chrono::duration<double>(2.0 * testing::timeScale()));
  p.signal(SIGINT);
  const auto status = p.wait(std::chrono::seconds(30));
  ASSERT_TRUE(status.has_value()) << "still running 30 s after SIGINT";
  EXPECT_EQ(*status, 130) << p.out() << p.err();
  const std::string err = p.err();
  EXPECT_NE(err.find("mvio run: interrupted by SIGINT at t = "), std::string::npos) << err;
  EXPECT_NE(err.find("cover what was processed"), std::string::npos) << err;

  for (const char* f :
       {"trajectory.tum", "states.csv", "trajectory_smoothed.tum", "states_smoothed.csv",
        "groundtruth.csv", "config.yaml", "metrics.json", "report.html"}) {
    EXPECT_TRUE(fs::is_regular_file(out / f)) << f;
  }
  expectNoTemporaryFiles(out);
  const std::vector<double> t = checkTumLines(out / "trajectory.tum");
  // At 20 Hz a second after initialising (at 2 s of data): some states, but not the 561 of
  // a whole run (2 s to 30 s).
  EXPECT_GE(t.size(), 5u);
  EXPECT_LT(t.size(), 500u);
  const nlohmann::json m = nlohmann::json::parse(slurp(out / "metrics.json"));
  EXPECT_EQ(m["interrupted"], true);
  const double until = m["processed_until_s"].get<double>();
  EXPECT_GT(until, 2.0);
  EXPECT_LT(until, 29.0);
  ASSERT_FALSE(t.empty());
  EXPECT_NEAR(t.back(), until, 1e-9);  // the last frame processed is the file's last state
  EXPECT_EQ(m["states"].get<std::size_t>(), t.size());
  EXPECT_LT(m["frames"].get<std::size_t>(), m["frames_in_sequence"].get<std::size_t>());
  // The other files cover the same part: the full states, the smoothed keyframes and the
  // ground truth (cut one IMU sample after the last frame).
  EXPECT_EQ(readFullStateCsv((out / "states.csv").string()).size(), t.size());
  const std::vector<double> kf = checkTumLines(out / "trajectory_smoothed.tum");
  ASSERT_FALSE(kf.empty());
  EXPECT_LE(kf.back(), until + 1e-9);
  const Trajectory gt = readFullStateCsv((out / "groundtruth.csv").string());
  ASSERT_FALSE(gt.empty());
  EXPECT_LE(nsToSeconds(gt.back().t_ns), until + 0.0051);
  EXPECT_NE(slurp(out / "report.html").find("interrupted"), std::string::npos);
}

// The known-association run stops inside the library's loop (runSimulatedSequence's stop flag):
// SIGTERM exits 143 with the outputs of the keyframes processed.
TEST(CliRunInterrupt, SigtermStopsTheKnownAssociationRun) {
  testing::TempDir dir;
  const fs::path out = dir.path() / "run";
  // 200 s of data: a few seconds of estimation, so the signal lands in the middle.
  testing::CliProcess p({"run", "--known-association", "--duration", "200", "--out", out.string()},
                        (dir.path() / "stdout").string(), (dir.path() / "stderr").string());
  ASSERT_TRUE(p.started());
  ASSERT_TRUE(p.waitForOutput("     5.0 ", std::chrono::seconds(30))) << p.out() << p.err();
  p.signal(SIGTERM);
  const auto status = p.wait(std::chrono::seconds(30));
  ASSERT_TRUE(status.has_value()) << "still running 30 s after SIGTERM";
  EXPECT_EQ(*status, 143) << p.out() << p.err();
  const std::string err = p.err();
  EXPECT_NE(err.find("mvio run: interrupted by SIGTERM at t = "), std::string::npos) << err;
  EXPECT_NE(err.find(" keyframes; the outputs in "), std::string::npos) << err;
  expectNoTemporaryFiles(out);
  const std::vector<double> t = checkTumLines(out / "trajectory.tum");
  const nlohmann::json m = nlohmann::json::parse(slurp(out / "metrics.json"));
  EXPECT_EQ(m["interrupted"], true);
  const double until = m["processed_until_s"].get<double>();
  EXPECT_GE(until, 5.0);
  EXPECT_LT(until, 199.0);
  ASSERT_FALSE(t.empty());
  EXPECT_NEAR(t.back(), until, 1e-9);
  EXPECT_EQ(readFullStateCsv((out / "states.csv").string()).size(), t.size());
}

TEST(CliRunDataset, ImagesThatDoNotMatchTheCalibrationAreNamed) {
  testing::TempDir dir;
  const fs::path root = dir.path() / "ds";
  fs::copy(std::string(MVIO_FIXTURES_DIR) + "/euroc_mini", root, fs::copy_options::recursive);
  for (const auto& e : fs::recursive_directory_iterator(root)) {
    fs::permissions(e.path(), fs::perms::owner_write, fs::perm_options::add);
  }
  const fs::path yaml = root / "mav0/cam0/sensor.yaml";
  std::string text = slurp(yaml);
  text.replace(text.find("resolution: [752, 480]"), 22, "resolution: [640, 480]");
  std::ofstream(yaml, std::ios::trunc) << text;
  const auto r = runCli(fmt::format("run '{}' --quiet", root.string()));
  EXPECT_EQ(r.status, 2) << r.out;
  EXPECT_NE(r.out.find(".png"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("the image is 752x480"), std::string::npos) << r.out;
}

TEST(CliRunDataset, TooShortARecordingSaysItDidNotInitialise) {
  const auto r = runCli(fmt::format("run '{}/euroc_mini' --quiet", MVIO_FIXTURES_DIR));
  EXPECT_EQ(r.status, 3) << r.out;
  EXPECT_NE(r.out.find("not initialised"), std::string::npos) << r.out;
  // The IMU noise in use: the fixture's sensor.yaml (EuRoC's) with the recording scales.
  EXPECT_NE(r.out.find("IMU noise (the dataset's): gyroscope 0.00016968 rad/s/sqrt(Hz), walk "
                       "1.9393e-05; accelerometer 0.016 m/s^2/sqrt(Hz) (8 x stated), walk "
                       "0.00075 (0.25 x stated)"),
            std::string::npos)
      << r.out;
}

TEST(CliRunConfig, AnInitialisationWindowThatCannotGrowIsRefused) {
  testing::TempDir dir;
  const std::string cfg = dir.write("c.yaml", "init:\n  keyframes: 10\n  max_keyframes: 10\n");
  const auto r = runCli(fmt::format("run --config '{}' --print-config", cfg));
  EXPECT_EQ(r.status, 2) << r.out;
  EXPECT_NE(r.out.find("init.max_keyframes"), std::string::npos) << r.out;
}

}  // namespace
}  // namespace mvio
