#include "run_output.h"

#include <algorithm>
#include <cmath>
#include <filesystem>

#include <fmt/format.h>

#include <mvio/core/error.h>
#include <mvio/io/html_report.h>
#include <mvio/io/output.h>

namespace mvio::app {
namespace {

/// The median (eval's statistics), none for no values.
std::optional<double> median(std::vector<double> v) {
  if (v.empty()) return std::nullopt;
  return eval::computeStats(std::move(v)).median;
}

nlohmann::json orNull(const std::optional<double>& v) {
  return v ? nlohmann::json(*v) : nlohmann::json(nullptr);
}

/// The ground truth a run is scored against: all of it, or for an interrupted run the part up
/// to the last frame processed and the next sample (interpolation needs one on each side).
Trajectory groundTruthOfProcessedPart(const RunRecord& run) {
  if (!run.interrupted) return run.ground_truth;
  Trajectory gt;
  for (const auto& g : run.ground_truth) {
    gt.push_back(g);
    if (g.t_ns >= run.processed_until_ns) break;
  }
  return gt;
}

ReportData reportData(const RunRecord& run, const Trajectory& ground_truth,
                      const eval::EvalResult& ev, const RunSummary& s) {
  ReportData d;
  d.title = run.title;
  const double t0 = nsToSeconds(run.online.front().t_ns);
  const auto add = [&](const std::string& k, const std::string& v) {
    d.summary.emplace_back(k, v);
  };
  add("source", run.source);
  if (run.interrupted) {
    add("interrupted", fmt::format("by a signal after {:.1f} s of data: everything on this page "
                                   "covers that part",
                                   nsToSeconds(run.processed_until_ns - run.start_ns)));
  }
  add("alignment", std::string(eval::alignmentName(ev.alignment)));
  add("ATE RMSE (online)",
      fmt::format("{:.4f} m ({})", ev.ate_m.rmse, percentOfDistance(ev.ate_m.rmse, ev.distance_m)));
  if (s.smoothed) add("ATE RMSE (smoothed)", fmt::format("{:.4f} m", s.smoothed->ate_m.rmse));
  add("rotation RMSE (online)", fmt::format("{:.3f} deg", ev.rotation_deg.rmse));
  for (const auto& r : ev.rpe) {
    if (r.count == 0) continue;
    add(fmt::format("RPE {:g} m", r.length_m),
        fmt::format("{:.3f} m ({:.2f}%), {:.3f} deg, {} segments", r.translation_m.mean,
                    r.translation_pct.mean, r.rotation_deg.mean, r.count));
  }
  if (s.nees) {
    add("mean pose NEES", fmt::format("{:.2f} (6 when consistent); {:.0f}% of poses inside the "
                                      "95% bounds",
                                      s.nees->mean, 100.0 * s.nees->fraction_within_95));
  }
  const auto& m = s.metrics;
  if (!m["backend_ms_median"].is_null()) {
    add("back-end median",
        fmt::format("{:.2f} ms per keyframe", m["backend_ms_median"].get<double>()));
  }
  if (!m["frontend_ms_median"].is_null()) {
    add("front-end median",
        fmt::format("{:.2f} ms per frame", m["frontend_ms_median"].get<double>()));
  }
  add("run time",
      fmt::format("{:.2f} s for {:.1f} s of data ({:.0f}x real time)", run.wall_s,
                  run.data_duration_s, run.data_duration_s / std::max(run.wall_s, 1e-9)));
  // The ground truth in the estimate's frame at the matched times, so the two overlay.
  d.estimate.name = "estimate (online)";
  for (const auto& x : run.online) {
    d.estimate.t_s.push_back(nsToSeconds(x.t_ns) - t0);
    d.estimate.x.push_back(x.T_w_b.translation().x());
    d.estimate.y.push_back(x.T_w_b.translation().y());
    d.estimate.z.push_back(x.T_w_b.translation().z());
  }
  d.ground_truth.name = "ground truth";
  for (const auto& g : ground_truth) {
    const Vec3 p = ev.transform.applyInverse(g.T_w_b).translation();
    d.ground_truth.t_s.push_back(nsToSeconds(g.t_ns) - t0);
    d.ground_truth.x.push_back(p.x());
    d.ground_truth.y.push_back(p.y());
    d.ground_truth.z.push_back(p.z());
  }
  for (const auto& e : ev.per_pose) {
    d.error_t_s.push_back(nsToSeconds(e.t_ns) - t0);
    d.position_error_m.push_back(e.position_m);
    d.rotation_error_deg.push_back(e.rotation_deg);
  }
  for (const auto& f : run.timing) {
    d.frame_t_s.push_back(nsToSeconds(f.t_ns) - t0);
    d.frontend_ms.push_back(f.frontend_ms.value_or(NAN));
    d.backend_ms.push_back(f.backend_ms.value_or(NAN));
  }
  if (std::all_of(d.frontend_ms.begin(), d.frontend_ms.end(),
                  [](double v) { return std::isnan(v); })) {
    d.frontend_ms.clear();
  }
  return d;
}

}  // namespace

std::string percentOfDistance(double error_m, double distance_m) {
  if (!(distance_m >= kMinDistanceForPercentM)) return fmt::format("over {:.2f} m", distance_m);
  return fmt::format("{:.2f}% of {:.1f} m", 100.0 * error_m / distance_m, distance_m);
}

RunSummary finishRun(const RunRecord& run, eval::Alignment alignment, const std::string& out) {
  RunSummary s;
  std::vector<double> fe, be;
  for (const auto& f : run.timing) {
    if (f.frontend_ms) fe.push_back(*f.frontend_ms);
    if (f.backend_ms) be.push_back(*f.backend_ms);
  }
  nlohmann::json& m = s.metrics;
  m["source"] = run.source;
  m["states"] = run.online.size();
  m["data_duration_s"] = run.data_duration_s;
  m["wall_s"] = run.wall_s;
  m["realtime_factor"] = run.data_duration_s / std::max(run.wall_s, 1e-9);
  m["frontend_ms_median"] = orNull(median(fe));
  m["backend_ms_median"] = orNull(median(be));
  m["interrupted"] = run.interrupted;
  // Seconds since the first frame; divided (not multiplied by 1e-9) so that 30 s reads 30.
  m["processed_until_s"] = static_cast<double>(run.processed_until_ns - run.start_ns) / 1e9;
  const Trajectory ground_truth = groundTruthOfProcessedPart(run);
  // The trajectories first: they are the run's result whatever the evaluation says.
  if (!out.empty()) {
    writeTumTrajectory(out + "/trajectory.tum", run.online);
    writeFullStateCsv(out + "/states.csv", run.online);
    writeTumTrajectory(out + "/trajectory_smoothed.tum", run.smoothed);
    writeFullStateCsv(out + "/states_smoothed.csv", run.smoothed);
    if (!run.config_yaml.empty()) writeFileAtomically(out + "/config.yaml", run.config_yaml);
  }
  // The whole run: a re-initialisation continues in the same world frame.
  if (!ground_truth.empty() && run.online.size() >= 2) {
    eval::EvalOptions o;
    o.alignment = alignment;
    // The covariances grow from the first state's prior: the NEES is taken with the estimate
    // anchored on the truth at its first pose (a simulation anchored in the truth's frame
    // takes it without any alignment, below).
    o.nees_frame = eval::NeesFrame::kFirstPose;
    try {
      s.online = eval::evaluate(run.online, ground_truth, o);
      m.update(eval::toJson(*s.online));
      s.nees = s.online->nees;
      if (run.smoothed.size() >= 2) {
        s.smoothed = eval::evaluate(run.smoothed, ground_truth, o);
        m["smoothed"] = eval::toJson(*s.smoothed);
      }
      if (run.anchored_in_ground_truth_frame) {
        o.alignment = eval::Alignment::kNone;
        o.nees_frame = eval::NeesFrame::kAligned;  // the identity
        const eval::EvalResult raw = eval::evaluate(run.online, ground_truth, o);
        s.nees = raw.nees;
        if (raw.nees) {
          m["nees"] = eval::toJson(raw)["nees"];
          m["nees"]["alignment"] = "none (the estimate is anchored in the ground-truth frame)";
        }
      }
    } catch (const InputError& e) {
      // E.g. an estimate outside the ground truth's time span: say so, keep the trajectories.
      s.online.reset();
      s.smoothed.reset();
      m["evaluation_error"] = e.what();
    }
  }
  m.update(run.extra);
  if (out.empty()) return s;
  if (s.online) {
    writeFullStateCsv(out + "/groundtruth.csv", ground_truth);
    writeFileAtomically(out + "/metrics.json", m.dump(2) + "\n");
    writeFileAtomically(out + "/report.html",
                        htmlReport(reportData(run, ground_truth, *s.online, s)));
  } else {
    // No scores for this run: leave no stale ones from an earlier run in the folder.
    for (const char* f : {"/groundtruth.csv", "/metrics.json", "/report.html"}) {
      std::error_code ec;
      std::filesystem::remove(out + f, ec);
    }
  }
  return s;
}

}  // namespace mvio::app
