// mvio eval: evaluate an estimated trajectory against ground truth (ATE, RPE, yaw drift,
// NEES), print a table and optionally write the metrics as JSON.
#include <algorithm>
#include <charconv>
#include <cmath>
#include <iostream>
#include <string>
#include <vector>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include <mvio/core/error.h>
#include <mvio/eval/trajectory_eval.h>
#include <mvio/io/output.h>
#include <mvio/io/trajectory_io.h>

#include "commands.h"

namespace mvio::app {
namespace {

struct EvalCliOptions {
  std::string est_path;
  std::string gt_path;
  std::string align = "posyaw";
  std::string nees_frame = "first";
  std::string segments = "auto";
  std::string json_path;
  double max_gap_s = 0.1;
};

/// "auto" (empty), "paper", "short" or a comma-separated list of lengths [m].
std::vector<double> parseSegments(const std::string& s) {
  if (s == "auto") return {};
  if (s == "paper") return eval::paperSegmentLengths();
  if (s == "short") return eval::shortSegmentLengths();
  std::vector<double> out;
  std::size_t start = 0;
  while (start <= s.size()) {
    const std::size_t comma = std::min(s.find(',', start), s.size());
    const std::string item = s.substr(start, comma - start);
    double v = 0.0;
    const auto [ptr, ec] = std::from_chars(item.data(), item.data() + item.size(), v);
    if (item.empty() || ec != std::errc() || ptr != item.data() + item.size() ||
        !std::isfinite(v) || v <= 0.0) {
      throw InputError("--segments", 0, "",
                       fmt::format("'{}' is not a positive length in metres (give a list such "
                                   "as 1,2,5,10, or auto, paper, short)",
                                   item));
    }
    out.push_back(v);
    start = comma + 1;
  }
  return out;
}

int runEval(const EvalCliOptions& o) {
  eval::EvalOptions opts;
  opts.alignment = *eval::parseAlignment(o.align);  // checked by CLI11
  opts.nees_frame = *eval::parseNeesFrame(o.nees_frame);  // checked by CLI11
  opts.max_gap_s = o.max_gap_s;
  opts.segment_lengths_m = parseSegments(o.segments);
  const DetectedTrajectory est = readTrajectoryAuto(o.est_path);
  const DetectedTrajectory gt = readTrajectoryAuto(o.gt_path);
  fmt::print("estimate:     {}: {}\n", o.est_path, est.description);
  fmt::print("ground truth: {}: {}\n", o.gt_path, gt.description);
  const eval::EvalResult r = eval::evaluate(est.states, gt.states, opts);
  fmt::print("{}", eval::formatTable(r));
  if (!o.json_path.empty()) {
    nlohmann::json j = eval::toJson(r);
    j["estimate"] = {{"path", o.est_path}, {"format", formatName(est.format)}};
    j["ground_truth"] = {{"path", o.gt_path}, {"format", formatName(gt.format)}};
    writeFileAtomically(o.json_path, j.dump(2) + "\n");
    fmt::print("wrote {}\n", o.json_path);
  }
  return 0;
}

}  // namespace

void addEvalCommand(CLI::App& app, int* exit_code) {
  auto o = std::make_shared<EvalCliOptions>();
  CLI::App* cmd = app.add_subcommand(
      "eval",
      "Evaluate an estimated trajectory against ground truth: the ground truth is interpolated "
      "at the estimate's times, the estimate aligned, and the absolute trajectory error (ATE), "
      "the relative pose error over travelled distance (RPE), the yaw drift and, when the "
      "estimate carries pose covariances, the pose NEES printed. Files: TUM, mvio full state, "
      "EuRoC ground truth or TUM-VI mocap (recognised by their first row).");
  cmd->add_option("--est", o->est_path, "estimated trajectory (TUM or mvio full-state CSV)")
      ->required()
      ->check(CLI::ExistingFile);
  cmd->add_option("--gt", o->gt_path,
                  "ground truth (EuRoC state_groundtruth_estimate0/data.csv, TUM-VI mocap, TUM "
                  "or mvio full state)")
      ->required()
      ->check(CLI::ExistingFile);
  cmd->add_option("--align", o->align,
                  "alignment: se3, sim3, posyaw (translation + yaw, for VIO) or none")
      ->check(CLI::IsMember({"se3", "sim3", "posyaw", "none"}))
      ->capture_default_str();
  cmd->add_option("--nees-frame", o->nees_frame,
                  "where the pose NEES compares the estimate with the ground truth: first (the "
                  "estimate anchored on the truth at its first pose, by yaw and translation: the "
                  "covariance of a VIO grows from its first state) or aligned (after --align)")
      ->check(CLI::IsMember({"first", "aligned"}))
      ->capture_default_str();
  cmd->add_option("--segments", o->segments,
                  "RPE segment lengths [m]: a list (1,2,5,10), paper (10,40,90,160,250,360), "
                  "short (1,2,5,10) or auto (the paper's that fit, else the short ones, else "
                  "fractions of the distance)")
      ->capture_default_str();
  cmd->add_option("--json", o->json_path, "write the metrics as JSON to this file");
  cmd->add_option("--max-gap", o->max_gap_s,
                  "skip estimates between ground-truth samples farther apart than this [s]")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  cmd->callback([o, exit_code] { *exit_code = runEval(*o); });
}

}  // namespace mvio::app
