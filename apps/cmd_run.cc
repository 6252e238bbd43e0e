// mvio run: the main job. Without a dataset it runs the estimator on the built-in simulated
// sequence (the paper's scenario, Knowl 10: a 3D circle of about 120 m, IMU at 200 Hz with
// the paper's noise and bias walks, a 752x480 camera at 20 Hz with 1-pixel noise, known data
// association) and scores it against the simulated truth.
#include <cmath>
#include <iostream>

#include <fmt/format.h>

#include <mvio/pipeline/sim_runner.h>

#include "commands.h"

namespace mvio::app {
namespace {

struct RunOptions {
  double duration_s = 80.0;
  std::uint64_t seed = 1;
  int landmarks = 600;
  bool quiet = false;
};

int runSimulatedVio(const RunOptions& o) {
  sim::VioScenarioParams sp;
  sp.duration_s = o.duration_s;
  sp.seed = o.seed;
  sp.num_landmarks = o.landmarks;
  const sim::VioScenario sc = sim::makeVioScenario(sp);
  const EstimatorParams ep = estimatorParamsFor(sc);
  fmt::print(
      "mvio run: built-in simulated sequence ({:.0f} s, {:.1f} m, {} landmarks, IMU {:.0f} Hz, "
      "camera {:.0f} Hz, keyframes every 0.5 s, seed {})\n",
      sp.duration_s, sc.distanceTravelled(), sp.num_landmarks, sp.imu_rate_hz, sp.camera_rate_hz,
      sp.seed);
  if (!o.quiet) {
    fmt::print("{:>8} {:>12} {:>13} {:>9} {:>12} {:>9}\n", "t [s]", "pos err [m]", "rot err [deg]",
               "NEES (6)", "backend [ms]", "factors");
  }
  int shown = 0;
  const SimRunResult r = runSimulatedSequence(sc, ep, 10, [&](const KeyframeEstimate& e) {
    if (o.quiet || ++shown % 10 != 0) return;
    const KeyframeError err = scoreKeyframe(e, sc);
    fmt::print("{:8.1f} {:12.3f} {:13.3f} {:9.2f} {:12.2f} {:9d}\n", nsToSeconds(e.t_ns),
               err.position_m, err.rotation_deg, err.nees, e.update_ms, e.vision_factors);
  });
  fmt::print("\n{} keyframes over {:.1f} m\n", r.online.size(), r.distance_m);
  fmt::print("online position RMSE   {:.3f} m, rotation RMSE {:.3f} deg\n",
             r.online_position_rmse_m, r.online_rotation_rmse_deg);
  fmt::print("smoothed position RMSE {:.3f} m, rotation RMSE {:.3f} deg\n",
             r.smoothed_position_rmse_m, r.smoothed_rotation_rmse_deg);
  fmt::print("mean pose NEES {:.2f} (6 for a consistent estimator)\n", r.mean_nees);
  fmt::print(
      "back-end per keyframe: median {:.2f} ms, 99th percentile {:.2f} ms; median over the "
      "first / last quarter {:.2f} / {:.2f} ms\n",
      r.backend_ms_median, r.backend_ms_p99, r.backend_ms_first_quarter, r.backend_ms_last_quarter);
  fmt::print("whole run {:.2f} s for {:.0f} s of data ({:.0f}x real time)\n", r.wall_s,
             sp.duration_s, sp.duration_s / std::max(r.wall_s, 1e-9));
  return 0;
}

}  // namespace

void addRunCommand(CLI::App& app, int* exit_code) {
  auto o = std::make_shared<RunOptions>();
  CLI::App* cmd = app.add_subcommand(
      "run",
      "Run the main job. Without a dataset: the estimator on the built-in simulated sequence "
      "(the paper's scenario), scored against the simulated truth.");
  cmd->add_option("--duration", o->duration_s, "simulated duration [s]")
      ->check(CLI::Range(2.0, 3600.0))
      ->capture_default_str();
  cmd->add_option("--landmarks", o->landmarks, "number of landmarks")
      ->check(CLI::Range(10, 100000))
      ->capture_default_str();
  cmd->add_option("--seed", o->seed, "random seed")->capture_default_str();
  cmd->add_flag("--quiet", o->quiet, "print only the summary");
  cmd->callback([o, exit_code] { *exit_code = runSimulatedVio(*o); });
}

}  // namespace mvio::app
