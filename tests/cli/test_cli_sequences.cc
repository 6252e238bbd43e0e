// `mvio experiment sequences` as a user runs it: two short rendered recordings written by
// `mvio simulate --render`, run two at once; the table's rows, its mean row, the JSON against
// `mvio eval` on each run's files, the figures; and the input it refuses before anything
// runs (a missing folder, two folders of the same name), and a run that fails.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <memory>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include <fmt/format.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "testing/run_cli.h"
#include "testing/temp_dir.h"

namespace mvio {
namespace {
namespace fs = std::filesystem;
using testing::runCli;

using testing::slurp;

/// A CSV file as rows of fields ("..." quoting, as the status of a failed row may need).
std::vector<std::vector<std::string>> readCsv(const fs::path& p) {
  std::vector<std::vector<std::string>> rows;
  std::istringstream in(slurp(p));
  std::string line;
  while (std::getline(in, line)) {
    std::vector<std::string> fields;
    std::string f;
    bool quoted = false;
    for (std::size_t i = 0; i < line.size(); ++i) {
      const char c = line[i];
      if (quoted) {
        if (c == '"' && i + 1 < line.size() && line[i + 1] == '"') {
          f += '"';
          ++i;
        } else if (c == '"') {
          quoted = false;
        } else {
          f += c;
        }
      } else if (c == '"') {
        quoted = true;
      } else if (c == ',') {
        fields.push_back(f);
        f.clear();
      } else {
        f += c;
      }
    }
    fields.push_back(f);
    rows.push_back(fields);
  }
  return rows;
}

TEST(CliSequences, RunsTwoRecordingsAndWritesTheTableWithMeanAndWorst) {
  testing::TempDir dir;
  const fs::path a = dir.path() / "A", b = dir.path() / "B", out = dir.path() / "R";
  // Both recordings rendered at once (about 11 s each on one core).
  std::vector<std::unique_ptr<testing::CliProcess>> sims;
  for (const auto& [folder, seed] : {std::pair{a, 1}, std::pair{b, 2}}) {
    sims.push_back(std::make_unique<testing::CliProcess>(
        std::vector<std::string>{"simulate", "--out", folder.string(), "--duration", "8",
                                 "--render", "--seed", std::to_string(seed)},
        folder.string() + "_simulate.out", folder.string() + "_simulate.err"));
    ASSERT_TRUE(sims.back()->started());
  }
  for (auto& sim : sims) {
    ASSERT_EQ(sim->wait(std::chrono::seconds(120)), std::optional<int>(0))
        << sim->out() << sim->err();
  }
  const auto start = std::chrono::steady_clock::now();
  const auto r = runCli(fmt::format("experiment sequences --out '{}' --threads 2 '{}' '{}'",
                                    out.string(), a.string(), b.string()));
  ASSERT_EQ(r.status, 0) << r.out;
  std::cout << "experiment sequences on two 8 s recordings: "
            << std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count()
            << " s\n";
  EXPECT_NE(r.out.find("A: done in"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("B: done in"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("| sequence | duration [s] |"), std::string::npos) << r.out;

  // results.csv: A, B, mean, worst.
  const auto csv = readCsv(out / "results.csv");
  ASSERT_EQ(csv.size(), 5u) << slurp(out / "results.csv");
  const auto& head = csv[0];
  std::map<std::string, std::size_t> col;
  for (std::size_t i = 0; i < head.size(); ++i) col[head[i]] = i;
  ASSERT_TRUE(col.count("ate_every_frame_posyaw_m")) << slurp(out / "results.csv");
  EXPECT_EQ(csv[1][0], "A");
  EXPECT_EQ(csv[2][0], "B");
  EXPECT_EQ(csv[3][0], "mean");
  EXPECT_EQ(csv[4][0], "worst");
  for (std::size_t i = 1; i < csv.size(); ++i) ASSERT_EQ(csv[i].size(), head.size());
  const std::size_t ate = col.at("ate_every_frame_posyaw_m");
  const double ate_a = std::stod(csv[1][ate]), ate_b = std::stod(csv[2][ate]);
  EXPECT_NEAR(std::stod(csv[3][ate]), 0.5 * (ate_a + ate_b), 1e-8 * (ate_a + ate_b));
  EXPECT_NEAR(std::stod(csv[4][ate]), std::max(ate_a, ate_b), 1e-8 * (ate_a + ate_b));
  // Every row of a successful run has its accuracy and timing columns.
  for (const char* k : {"ate_every_frame_se3_m", "ate_smoothed_posyaw_m", "drift_pct",
                        "initialized_after_s", "backend_ms_median", "realtime_factor",
                        "keyframe_nees"}) {
    EXPECT_FALSE(csv[1].at(col.at(k)).empty()) << k;
  }

  // results.json against `mvio eval` on each run's own files.
  const auto j = nlohmann::json::parse(slurp(out / "results.json"));
  EXPECT_NE(j.at("command").get<std::string>().find("experiment sequences"), std::string::npos);
  ASSERT_EQ(j.at("sequences").size(), 2u);
  for (const auto& s : j.at("sequences")) {
    const std::string name = s.at("name").get<std::string>();
    const fs::path run = out / name;
    const std::string eval_json = (dir.path() / (name + "_eval.json")).string();
    const auto e = runCli(fmt::format("eval --est '{}' --gt '{}' --align posyaw --json '{}'",
                                      (run / "states.csv").string(),
                                      (run / "groundtruth.csv").string(), eval_json));
    ASSERT_EQ(e.status, 0) << e.out;
    const auto ej = nlohmann::json::parse(slurp(eval_json));
    EXPECT_NEAR(s.at("ate_every_frame_posyaw_m").get<double>(), ej.at("ate_rmse_m").get<double>(),
                1e-9)
        << name;
    EXPECT_TRUE(s.at("ok").get<bool>());
    EXPECT_EQ(s.at("exit_code").get<int>(), 0);
    EXPECT_TRUE(fs::exists(run / "log.txt"));
    EXPECT_TRUE(fs::exists(out / (name + ".svg"))) << name;
  }
  EXPECT_NEAR(j.at("mean").at("ate_every_frame_posyaw_m").get<double>(), 0.5 * (ate_a + ate_b),
              1e-8 * (ate_a + ate_b));
  const std::string svg = slurp(out / "A.svg");
  EXPECT_NE(svg.find("<svg"), std::string::npos);
  EXPECT_NE(svg.find("x [m]"), std::string::npos);
  const std::string md = slurp(out / "results.md");
  EXPECT_EQ(md.rfind("`mvio experiment sequences --out", 0), 0u) << md;
  EXPECT_NE(md.find("| worst |"), std::string::npos) << md;
}

TEST(CliSequences, MissingFolderExitsTwoNamingItAndWritesNothing) {
  testing::TempDir dir;
  fs::create_directories(dir.path() / "present");
  const fs::path missing = dir.path() / "absent", out = dir.path() / "R";
  const auto r = runCli(fmt::format("experiment sequences --out '{}' '{}' '{}'", out.string(),
                                    (dir.path() / "present").string(), missing.string()));
  EXPECT_EQ(r.status, 2) << r.out;
  EXPECT_NE(r.out.find(missing.string() + ": no such folder"), std::string::npos) << r.out;
  EXPECT_FALSE(fs::exists(out));
}

TEST(CliSequences, TwoFoldersOfTheSameNameExitTwo) {
  testing::TempDir dir;
  fs::create_directories(dir.path() / "x" / "S");
  fs::create_directories(dir.path() / "y" / "S" / "mav0");
  const fs::path out = dir.path() / "R";
  const auto r = runCli(fmt::format("experiment sequences --out '{}' '{}' '{}'", out.string(),
                                    (dir.path() / "x" / "S").string(),
                                    (dir.path() / "y" / "S" / "mav0").string()));
  EXPECT_EQ(r.status, 2) << r.out;
  EXPECT_NE(r.out.find("the same name 'S'"), std::string::npos) << r.out;
  EXPECT_FALSE(fs::exists(out));
}

TEST(CliSequences, AFailedRunGetsARowSayingSoAndExitsNonzero) {
  testing::TempDir dir;
  fs::create_directories(dir.path() / "empty");
  const fs::path out = dir.path() / "R";
  const auto r = runCli(fmt::format("experiment sequences --out '{}' '{}'", out.string(),
                                    (dir.path() / "empty").string()));
  EXPECT_EQ(r.status, 1) << r.out;
  EXPECT_NE(r.out.find("empty: failed (exit 2)"), std::string::npos) << r.out;
  const auto csv = readCsv(out / "results.csv");
  ASSERT_EQ(csv.size(), 4u) << slurp(out / "results.csv");
  EXPECT_EQ(csv[1][0], "empty");
  EXPECT_EQ(csv[1][1].rfind("failed (exit 2): ", 0), 0u) << csv[1][1];
  EXPECT_TRUE(fs::exists(out / "empty" / "log.txt"));
  EXPECT_FALSE(fs::exists(out / "empty.svg"));
  const auto j = nlohmann::json::parse(slurp(out / "results.json"));
  EXPECT_EQ(j.at("sequences").at(0).at("exit_code").get<int>(), 2);
  EXPECT_FALSE(j.at("sequences").at(0).at("ok").get<bool>());
}

}  // namespace
}  // namespace mvio
