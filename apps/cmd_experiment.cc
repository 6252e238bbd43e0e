// mvio experiment preintegration: preintegrates a simulated IMU stream (the paper's noise,
// Knowl 10) between keyframes and compares each prediction with the simulated truth, with
// the NEES of the residual against the preintegrated covariance as a consistency check.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <iostream>

#include <unistd.h>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include <mvio/core/error.h>
#include <mvio/experiments/bias_correction.h>
#include <mvio/experiments/euler_comparison.h>
#include <mvio/experiments/faults.h>
#include <mvio/experiments/monte_carlo.h>
#include <mvio/imu/preintegration.h>
#include <mvio/io/output.h>
#include <mvio/pipeline/config.h>
#include <mvio/pipeline/estimator.h>
#include <mvio/pipeline/sim_runner.h>
#include <mvio/sim/imu_simulator.h>
#include <mvio/sim/vio_scenario.h>

#include "commands.h"

namespace mvio::app {
namespace {

struct PreintegrationExperimentOptions {
  double duration_s = 30.0;
  double keyframe_interval_s = 0.5;
  double imu_rate_hz = 200.0;
  std::uint64_t seed = 1;
  bool quiet = false;
};

int runPreintegrationExperiment(const PreintegrationExperimentOptions& o) {
  sim::ImuSimOptions so;
  so.rate_hz = o.imu_rate_hz;
  so.duration_s = o.duration_s;
  so.seed = o.seed;
  so.add_noise = true;
  // Constant biases: Sigma_ij models the white noise only; a bias drifting inside the
  // interval is the bias random-walk factor's business and would inflate the NEES.
  so.bias_random_walk = false;
  // The paper's simulation noise (Knowl 10).
  so.params = ImuParams::paperSimulation();
  so.initial_bias = ImuBias(Vec3(0.002, -0.003, 0.001), Vec3(0.05, -0.04, 0.03));
  const sim::CircleTrajectory trajectory;
  const sim::SimulatedImu imu = sim::simulateImu(trajectory, so);

  const auto steps_per_kf =
      static_cast<std::size_t>(std::llround(o.keyframe_interval_s * o.imu_rate_hz));
  if (steps_per_kf < 1 || steps_per_kf >= imu.samples.size()) {
    std::cerr << "mvio experiment preintegration: keyframe interval must cover 1 to "
              << imu.samples.size() - 1 << " IMU samples\n";
    return 2;
  }
  fmt::print(
      "mvio experiment preintegration: {:.0f} s of IMU at {:.0f} Hz (circle trajectory, "
      "paper noise, constant bias), keyframes every {:.2f} s\n",
      o.duration_s, o.imu_rate_hz, o.keyframe_interval_s);
  fmt::print(
      "Each interval is preintegrated at the true bias of keyframe i, predicted from the "
      "true state i and compared with the true state j.\n");
  if (!o.quiet) {
    fmt::print("{:>8} {:>12} {:>12} {:>12} {:>10}\n", "t [s]", "pos err [mm]", "vel err [mm/s]",
               "rot err [deg]", "NEES (9)");
  }

  double nees_sum = 0.0, pos_sq = 0.0, rot_sq = 0.0;
  int intervals = 0;
  std::size_t steps = 0;
  double integrate_seconds = 0.0;
  for (std::size_t i = 0; i + steps_per_kf < imu.samples.size(); i += steps_per_kf) {
    const std::size_t j = i + steps_per_kf;
    const double ti = nsToSeconds(imu.samples[i].t_ns), tj = nsToSeconds(imu.samples[j].t_ns);
    const NavState x_i = trajectory.at(ti).state;
    const NavState x_j = trajectory.at(tj).state;
    PreintegratedImu pim(so.params, so.initial_bias);
    const auto start = std::chrono::steady_clock::now();
    for (std::size_t k = i; k < j; ++k) {
      pim.integrate(imu.samples[k].omega_b, imu.samples[k].acc_b,
                    nsToSeconds(imu.samples[k + 1].t_ns - imu.samples[k].t_ns));
    }
    integrate_seconds +=
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    steps += j - i;

    const NavState pred = pim.predict(x_i, so.initial_bias);
    const double pos_err = (pred.position() - x_j.position()).norm();
    const double vel_err = (pred.velocity() - x_j.velocity()).norm();
    const double rot_err = x_j.rotation().local(pred.rotation()).norm();
    const Vec9 r =
        pim.residual(x_i.pose(), x_i.velocity(), x_j.pose(), x_j.velocity(), so.initial_bias);
    const double nees = r.dot(pim.covariance().ldlt().solve(r));
    nees_sum += nees;
    pos_sq += pos_err * pos_err;
    rot_sq += rot_err * rot_err;
    ++intervals;
    if (!o.quiet) {
      fmt::print("{:8.2f} {:12.3f} {:12.3f} {:12.5f} {:10.2f}\n", tj, 1e3 * pos_err, 1e3 * vel_err,
                 rot_err * 180.0 / M_PI, nees);
    }
  }
  const double mean_nees = nees_sum / intervals;
  // The mean of N chi-square(9) values has standard deviation sqrt(18 / N).
  const double band = 3.0 * std::sqrt(18.0 / intervals);
  fmt::print("\n{} intervals: position RMSE {:.3f} mm, rotation RMSE {:.5f} deg\n", intervals,
             1e3 * std::sqrt(pos_sq / intervals), std::sqrt(rot_sq / intervals) * 180.0 / M_PI);
  fmt::print("mean NEES {:.2f}; a consistent 9x9 covariance gives 9 +- {:.2f} (3 sigma): {}\n",
             mean_nees, band, std::abs(mean_nees - 9.0) <= band ? "consistent" : "INCONSISTENT");
  fmt::print("preintegration: {:.0f} ns per IMU sample ({} samples)\n",
             1e9 * integrate_seconds / static_cast<double>(steps), steps);
  return 0;
}

struct BiasCorrectionOptions {
  std::string out;
  BiasCorrectionParams params;
};

int runBiasCorrection(const BiasCorrectionOptions& o) {
  const BiasCorrectionResult r = runBiasCorrectionExperiment(o.params);
  std::string csv =
      "bias_change,rotation_error_deg,velocity_error_mps,position_error_m,"
      "uncorrected_rotation_deg,uncorrected_velocity_mps,uncorrected_position_m\n";
  fmt::print("{:>10} {:>14} {:>14} {:>14}   (first-order correction vs integrating again)\n",
             "|db|", "rot [deg]", "vel [m/s]", "pos [m]");
  std::vector<double> x, er, ev, ep, ur, uv, up;
  for (const auto& row : r.rows) {
    csv += fmt::format("{:.6e},{:.6e},{:.6e},{:.6e},{:.6e},{:.6e},{:.6e}\n", row.size,
                       row.rotation_deg, row.velocity_mps, row.position_m,
                       row.uncorrected_rotation_deg, row.uncorrected_velocity_mps,
                       row.uncorrected_position_m);
    fmt::print("{:10.2e} {:14.3e} {:14.3e} {:14.3e}\n", row.size, row.rotation_deg,
               row.velocity_mps, row.position_m);
    x.push_back(row.size);
    er.push_back(row.rotation_deg);
    ev.push_back(row.velocity_mps);
    ep.push_back(row.position_m);
    ur.push_back(row.uncorrected_rotation_deg);
    uv.push_back(row.uncorrected_velocity_mps);
    up.push_back(row.uncorrected_position_m);
  }
  fmt::print(
      "log-log slopes (2 = second-order error): rotation {:.2f}, velocity {:.2f}, "
      "position {:.2f}\n",
      r.slope_rotation, r.slope_velocity, r.slope_position);
  PlotOptions po;
  po.title = fmt::format("First-order bias correction vs integrating again ({:.1f} s, {:.0f} Hz)",
                         o.params.interval_s, o.params.imu_rate_hz);
  po.x_label = "size of the bias change |db|";
  po.y_label = "error (deg, m/s, m)";
  po.log_x = po.log_y = true;
  const std::string svg = svgLinePlot({{"rotation [deg]", x, er, false, 0},
                                       {"velocity [m/s]", x, ev, false, 1},
                                       {"position [m]", x, ep, false, 2},
                                       {"rotation, uncorrected", x, ur, true, 0},
                                       {"velocity, uncorrected", x, uv, true, 1},
                                       {"position, uncorrected", x, up, true, 2}},
                                      po);
  nlohmann::ordered_json j;
  j["experiment"] = "bias-correction";
  j["interval_s"] = o.params.interval_s;
  j["imu_rate_hz"] = o.params.imu_rate_hz;
  j["directions_per_size"] = o.params.directions;
  j["seed"] = o.params.seed;
  j["bias_change"] = x;
  j["rotation_error_deg"] = er;
  j["velocity_error_mps"] = ev;
  j["position_error_m"] = ep;
  j["slope_rotation"] = r.slope_rotation;
  j["slope_velocity"] = r.slope_velocity;
  j["slope_position"] = r.slope_position;
  writeFileAtomically(o.out + "/bias_correction.csv", csv);
  writeFileAtomically(o.out + "/bias_correction.svg", svg);
  writeFileAtomically(o.out + "/summary.json", j.dump(2) + "\n");
  fmt::print("wrote {0}/bias_correction.csv, {0}/bias_correction.svg, {0}/summary.json\n", o.out);
  return 0;
}

struct FaultOptions {
  std::string out;
  double duration_s = 20.0;
  std::vector<std::string> only;
  std::uint64_t seed = 1;
};

int runFaultExperiment(const FaultOptions& o) {
  FaultRunParams p = defaultFaultRunParams(o.duration_s);
  p.scenario.seed = o.seed;
  std::vector<FaultCase> cases = standardFaultCases(o.duration_s);
  if (!o.only.empty()) {
    std::vector<FaultCase> chosen;
    for (const auto& name : o.only) {
      const auto it = std::find_if(cases.begin(), cases.end(),
                                   [&](const FaultCase& c) { return c.name == name; });
      if (it == cases.end()) {
        std::string names;
        for (const auto& c : cases) names += (names.empty() ? "" : ", ") + c.name;
        throw InputError("--only", 0, "", fmt::format("no fault case '{}' (cases: {})", name, names));
      }
      chosen.push_back(*it);
    }
    cases = std::move(chosen);
  }
  fmt::print("mvio experiment faults: {} cases on the rendered sequence ({:.0f} s, seed {})\n",
             cases.size(), o.duration_s, o.seed);
  fmt::print("| fault | what is done | expected | refused | re-inits | NaN | ATE [m] | result |\n");
  fmt::print("|---|---|---|---|---|---|---|---|\n");
  nlohmann::json j;
  j["experiment"] = "faults";
  j["duration_s"] = o.duration_s;
  j["seed"] = o.seed;
  std::string csv =
      "fault,passed,crashed,frames,frames_estimated,refused,reinitializations,non_finite,ate_m,"
      "wall_s,duration_s,initialized_after_s,keyframes,rest_frames,rest_keyframes,rest_drift_m,"
      "rest_max_speed_mps\n";
  int failed = 0;
  for (const FaultCase& c : cases) {
    const FaultOutcome r = runFaultCase(p, c);
    failed += r.passed ? 0 : 1;
    fmt::print("| {} | {} | {} | {} | {} | {} | {} | {} |\n", c.name, c.description, c.expected,
               r.refused_inputs, r.reinitializations, r.non_finite_outputs,
               r.ate_m ? fmt::format("{:.3f}", *r.ate_m) : "-",
               r.passed ? "pass" : "FAIL: " + r.verdict);
    std::fflush(stdout);
    const double duration_s = c.duration_s > 0.0 ? c.duration_s : o.duration_s;
    const bool has_rest = c.rest_to_s > c.rest_from_s;
    csv += fmt::format("{},{},{},{},{},{},{},{},{},{:.2f},{},{},{},{},{},{},{}\n", c.name,
                       r.passed ? 1 : 0, r.crashed ? 1 : 0, r.frames, r.frames_estimated,
                       r.refused_inputs, r.reinitializations, r.non_finite_outputs,
                       r.ate_m ? fmt::format("{:.4f}", *r.ate_m) : "", r.wall_s, duration_s,
                       r.initialized_after_s ? fmt::format("{:.2f}", *r.initialized_after_s) : "",
                       r.keyframes, has_rest ? fmt::format("{}", r.rest_frames) : "",
                       has_rest ? fmt::format("{}", r.rest_keyframes) : "",
                       has_rest ? fmt::format("{:.4f}", r.rest_drift_m) : "",
                       has_rest ? fmt::format("{:.4f}", r.rest_max_speed) : "");
    if (has_rest) {
      fmt::print("  {}: {}; {} keyframes; at rest ({:.1f} s to {:.1f} s): {} frames estimated, "
                 "{} keyframes, {} features (median), position moved {:.3f} m, speed at most "
                 "{:.3f} m/s\n",
                 c.name, r.initialization.empty() ? "never initialised" : r.initialization,
                 r.keyframes, c.rest_from_s, c.rest_to_s, r.rest_frames, r.rest_keyframes,
                 r.rest_median_features, r.rest_drift_m, r.rest_max_speed);
    }
    nlohmann::json e;
    e["name"] = c.name;
    e["description"] = c.description;
    e["expected"] = c.expected;
    e["passed"] = r.passed;
    e["verdict"] = r.verdict;
    e["crashed"] = r.crashed;
    e["frames"] = r.frames;
    e["frames_estimated"] = r.frames_estimated;
    e["refused_inputs"] = r.refused_inputs;
    e["refused_examples"] = r.refused_messages;
    e["reinitializations"] = r.reinitializations;
    e["non_finite_outputs"] = r.non_finite_outputs;
    e["events"] = r.events;
    e["ate_m"] = r.ate_m ? nlohmann::json(*r.ate_m) : nlohmann::json();
    e["distance_m"] = r.distance_m;
    e["initialized_after_s"] =
        r.initialized_after_s ? nlohmann::json(*r.initialized_after_s) : nlohmann::json();
    e["wall_s"] = r.wall_s;
    e["duration_s"] = duration_s;
    e["keyframes"] = r.keyframes;
    e["initialization"] = r.initialization;
    if (has_rest) {
      e["rest"] = {{"from_s", c.rest_from_s},
                   {"to_s", c.rest_to_s},
                   {"frames_estimated", r.rest_frames},
                   {"keyframes", r.rest_keyframes},
                   {"median_features", r.rest_median_features},
                   {"drift_m", r.rest_drift_m},
                   {"drift_smoothed_m", r.rest_drift_smoothed_m},
                   {"max_speed_mps", r.rest_max_speed}};
    }
    j["cases"].push_back(e);
  }
  j["failed"] = failed;
  if (!o.out.empty()) {
    writeFileAtomically(o.out + "/faults.csv", csv);
    writeFileAtomically(o.out + "/summary.json", j.dump(2) + "\n");
    fmt::print("wrote {0}/faults.csv, {0}/summary.json\n", o.out);
  }
  if (failed > 0) fmt::print("{} of {} cases did not behave as expected\n", failed, cases.size());
  return failed > 0 ? 1 : 0;
}

struct MonteCarloOptions {
  std::string out;
  int runs = 50;
  double duration_s = 80.0;
  int threads = 2;
  std::uint64_t seed = 1;
  std::string config_path;
};

double rmsOf(const std::vector<double>& v) {
  double s = 0;
  for (double x : v) s += x * x;
  return v.empty() ? 0.0 : std::sqrt(s / static_cast<double>(v.size()));
}

int runMonteCarloExperiment(const MonteCarloOptions& o) {
  MonteCarloParams p;
  p.runs = o.runs;
  p.threads = o.threads;
  p.scenario.duration_s = o.duration_s;
  p.scenario.seed = o.seed;
  RunConfig config;
  if (!o.config_path.empty()) {
    config = loadRunConfig(o.config_path);
    p.estimator = estimatorParamsFrom(config, p.scenario.focal);
  }
  fmt::print("mvio experiment montecarlo: {} runs of {:.0f} s on {} threads\n", o.runs,
             o.duration_s, o.threads);
  // Progress on the terminal only (a log file gets just the result).
  const bool tty = isatty(fileno(stderr)) != 0;
  const MonteCarloResult r = runMonteCarlo(p, [tty](int done, int total) {
    if (!tty) return;
    std::cerr << fmt::format("\r  run {}/{}", done, total) << (done == total ? "\n" : "")
              << std::flush;
  });
  std::string csv =
      "t_s,nees_mean,position_rmse_m,rotation_rmse_deg,roll_pitch_rmse_deg,yaw_rmse_deg\n";
  for (std::size_t k = 0; k < r.t_s.size(); ++k) {
    csv += fmt::format("{:.3f},{:.6f},{:.6f},{:.6f},{:.6f},{:.6f}\n", r.t_s[k], r.nees_mean[k],
                       r.position_rmse_m[k], r.rotation_rmse_deg[k], r.roll_pitch_rmse_deg[k],
                       r.yaw_rmse_deg[k]);
  }
  PlotOptions nees_plot;
  nees_plot.title =
      fmt::format("Average pose NEES over {} runs, acceptance region [{:.2f}, {:.2f}]", o.runs,
                  r.nees_low, r.nees_high);
  nees_plot.x_label = "time [s]";
  nees_plot.y_label = "average NEES (6-D pose)";
  const std::vector<double> lo(r.t_s.size(), r.nees_low), hi(r.t_s.size(), r.nees_high);
  const std::string nees_svg = svgLinePlot({{"average NEES", r.t_s, r.nees_mean, false, 0},
                                            {"lower bound", r.t_s, lo, true, 1},
                                            {"upper bound", r.t_s, hi, true, 1}},
                                           nees_plot);
  PlotOptions err_plot;
  err_plot.title = fmt::format("Errors over {} runs (RMSE over runs, online estimates)", o.runs);
  err_plot.x_label = "time [s]";
  err_plot.y_label = "RMSE (m, deg)";
  const std::string err_svg =
      svgLinePlot({{"position [m]", r.t_s, r.position_rmse_m, false, 0},
                   {"yaw [deg]", r.t_s, r.yaw_rmse_deg, false, 1},
                   {"roll and pitch [deg]", r.t_s, r.roll_pitch_rmse_deg, false, 2}},
                  err_plot);
  double pos_all = 0, rot_all = 0;
  for (std::size_t k = 0; k < r.t_s.size(); ++k) {
    pos_all += r.position_rmse_m[k] * r.position_rmse_m[k];
    rot_all += r.rotation_rmse_deg[k] * r.rotation_rmse_deg[k];
  }
  nlohmann::ordered_json j;
  j["experiment"] = "montecarlo";
  j["runs"] = o.runs;
  j["duration_s"] = o.duration_s;
  j["alpha_each_tail"] = p.alpha;
  j["nees_bounds"] = {r.nees_low, r.nees_high};
  j["fraction_of_keyframes_inside"] = r.fraction_inside;
  j["t_s"] = r.t_s;
  j["nees_mean"] = r.nees_mean;
  j["position_rmse_m"] = std::sqrt(pos_all / static_cast<double>(r.t_s.size()));
  j["rotation_rmse_deg"] = std::sqrt(rot_all / static_cast<double>(r.t_s.size()));
  j["position_rmse_m_per_keyframe"] = r.position_rmse_m;
  j["yaw_rmse_deg_per_keyframe"] = r.yaw_rmse_deg;
  j["roll_pitch_rmse_deg_per_keyframe"] = r.roll_pitch_rmse_deg;
  j["run_online_position_rmse_m"] = r.run_online_position_rmse_m;
  j["run_smoothed_position_rmse_m"] = r.run_smoothed_position_rmse_m;
  j["run_online_rotation_rmse_deg"] = r.run_online_rotation_rmse_deg;
  j["run_smoothed_rotation_rmse_deg"] = r.run_smoothed_rotation_rmse_deg;
  j["run_backend_ms_median"] = r.backend_ms_median_per_run;
  j["wall_s"] = r.wall_s;
  j["config_yaml"] = formatRunConfig(config);
  writeFileAtomically(o.out + "/montecarlo.csv", csv);
  writeFileAtomically(o.out + "/nees.svg", nees_svg);
  writeFileAtomically(o.out + "/errors.svg", err_svg);
  writeFileAtomically(o.out + "/summary.json", j.dump(2) + "\n");
  double nees_avg = 0;
  for (std::size_t k = 1; k < r.nees_mean.size(); ++k) nees_avg += r.nees_mean[k];
  nees_avg /= std::max<std::size_t>(1, r.nees_mean.size() - 1);
  fmt::print(
      "average NEES over time {:.2f}; acceptance region [{:.2f}, {:.2f}]; {:.0f}% of "
      "keyframes inside\n",
      nees_avg, r.nees_low, r.nees_high, 100.0 * r.fraction_inside);
  fmt::print(
      "per run: online position RMSE {:.3f} m (RMS over runs), smoothed {:.3f} m; "
      "rotation {:.3f} / {:.3f} deg\n",
      rmsOf(r.run_online_position_rmse_m), rmsOf(r.run_smoothed_position_rmse_m),
      rmsOf(r.run_online_rotation_rmse_deg), rmsOf(r.run_smoothed_rotation_rmse_deg));
  fmt::print("final keyframe: position RMSE {:.3f} m, yaw {:.3f} deg, roll/pitch {:.3f} deg\n",
             r.position_rmse_m.back(), r.yaw_rmse_deg.back(), r.roll_pitch_rmse_deg.back());
  fmt::print("{:.1f} s for {} runs; wrote {}/montecarlo.csv, nees.svg, errors.svg, summary.json\n",
             r.wall_s, o.runs, o.out);
  return 0;
}

struct BiasExperimentOptions {
  std::string out;
  double duration_s = 80.0;
  std::uint64_t seed = 1;
};

int runBiasExperiment(const BiasExperimentOptions& o) {
  sim::VioScenarioParams sp;
  sp.duration_s = o.duration_s;
  sp.seed = o.seed;
  const sim::VioScenario sc = sim::makeVioScenario(sp);
  const EstimatorParams ep = estimatorParamsFor(sc);
  // The estimator starts from a zero bias (the truth is not known to it), with the prior
  // standard deviations of EstimatorParams.
  Estimator est(ep, sc.frames.front().t_ns, sc.truth(0), ImuBias());
  std::size_t k = 0;
  std::vector<double> t;
  std::vector<std::vector<double>> est_g(3), true_g(3), est_a(3), true_a(3);
  std::string csv =
      "t_s,bg_x,bg_y,bg_z,true_bg_x,true_bg_y,true_bg_z,ba_x,ba_y,ba_z,true_ba_x,true_ba_y,true_ba_"
      "z\n";
  double eg2 = 0, ea2 = 0, zg2 = 0, za2 = 0;  // estimate errors, and the zero guess's
  int n = 0;
  for (std::size_t f = 10; f < sc.frames.size(); f += 10) {
    const sim::CameraFrame& fr = sc.frames[f];
    while (k < sc.imu.samples.size() && sc.imu.samples[k].t_ns <= fr.t_ns)
      est.addImu(sc.imu.samples[k++]);
    const KeyframeEstimate e = est.addKeyframe(fr.t_ns, visualObservations(fr));
    const ImuBias tb = sc.trueBias(fr.t_ns);
    t.push_back(nsToSeconds(fr.t_ns));
    csv += fmt::format("{:.3f}", t.back());
    for (const Vec3* v : {&e.bias.gyro(), &tb.gyro(), &e.bias.acc(), &tb.acc()}) {
      csv += fmt::format(",{:.6e},{:.6e},{:.6e}", v->x(), v->y(), v->z());
    }
    csv += "\n";
    for (int a = 0; a < 3; ++a) {
      est_g[a].push_back(e.bias.gyro()[a]);
      true_g[a].push_back(tb.gyro()[a]);
      est_a[a].push_back(e.bias.acc()[a]);
      true_a[a].push_back(tb.acc()[a]);
    }
    eg2 += (e.bias.gyro() - tb.gyro()).squaredNorm();
    ea2 += (e.bias.acc() - tb.acc()).squaredNorm();
    zg2 += tb.gyro().squaredNorm();
    za2 += tb.acc().squaredNorm();
    ++n;
  }
  const auto plot = [&](const char* what, const char* unit,
                        const std::vector<std::vector<double>>& e,
                        const std::vector<std::vector<double>>& tr) {
    PlotOptions po;
    po.title = fmt::format("{} bias: estimated (online, solid) and true (dashed)", what);
    po.x_label = "time [s]";
    po.y_label = unit;
    std::vector<PlotSeries> s;
    const char* axis[] = {"x", "y", "z"};
    for (int a = 0; a < 3; ++a)
      s.push_back({fmt::format("{} estimated", axis[a]), t, e[a], false, a});
    for (int a = 0; a < 3; ++a) s.push_back({fmt::format("{} true", axis[a]), t, tr[a], true, a});
    return svgLinePlot(s, po);
  };
  nlohmann::ordered_json j;
  j["experiment"] = "bias";
  j["duration_s"] = o.duration_s;
  j["seed"] = o.seed;
  j["gyro_bias_rmse_rad_s"] = std::sqrt(eg2 / n);
  j["accel_bias_rmse_m_s2"] = std::sqrt(ea2 / n);
  // For scale: the same RMSE for an estimator that kept the zero initial guess.
  j["zero_guess_gyro_bias_rmse_rad_s"] = std::sqrt(zg2 / n);
  j["zero_guess_accel_bias_rmse_m_s2"] = std::sqrt(za2 / n);
  const ImuBias tb_end = sc.trueBias(sc.frames.back().t_ns);
  const KeyframeEstimate last = est.estimate(est.numKeyframes() - 1);
  j["final_gyro_bias_error_rad_s"] = (last.bias.gyro() - tb_end.gyro()).norm();
  j["final_accel_bias_error_m_s2"] = (last.bias.acc() - tb_end.acc()).norm();
  j["initial_gyro_bias_error_rad_s"] = sc.trueBias(0).gyro().norm();
  j["initial_accel_bias_error_m_s2"] = sc.trueBias(0).acc().norm();
  writeFileAtomically(o.out + "/bias.csv", csv);
  writeFileAtomically(o.out + "/bias_gyro.svg", plot("Gyroscope", "bias [rad/s]", est_g, true_g));
  writeFileAtomically(o.out + "/bias_accel.svg",
                      plot("Accelerometer", "bias [m/s^2]", est_a, true_a));
  writeFileAtomically(o.out + "/summary.json", j.dump(2) + "\n");
  fmt::print(
      "bias estimation from a zero initial guess ({:.0f} s): gyro error {:.2e} -> {:.2e} "
      "rad/s (RMSE {:.2e}), accelerometer {:.3f} -> {:.3f} m/s^2 (RMSE {:.3f})\n",
      o.duration_s, j["initial_gyro_bias_error_rad_s"].get<double>(),
      j["final_gyro_bias_error_rad_s"].get<double>(), j["gyro_bias_rmse_rad_s"].get<double>(),
      j["initial_accel_bias_error_m_s2"].get<double>(),
      j["final_accel_bias_error_m_s2"].get<double>(), j["accel_bias_rmse_m_s2"].get<double>());
  fmt::print("wrote {0}/bias.csv, bias_gyro.svg, bias_accel.svg, summary.json\n", o.out);
  return 0;
}

struct EulerOptions {
  std::string out;
  EulerComparisonParams params;
};

int runEulerExperiment(const EulerOptions& o) {
  const EulerComparisonResult r = runEulerComparison(o.params);
  std::string csv = "pitch_deg,kl_so3,kl_euler\n";
  fmt::print("{:>10} {:>12} {:>12}   KL divergence of the propagated covariance vs Monte Carlo\n",
             "pitch", "SO(3)", "Euler");
  for (std::size_t i = 0; i < r.pitch_deg.size(); ++i) {
    csv += fmt::format("{},{:.6e},{:.6e}\n", r.pitch_deg[i], r.kl_so3[i], r.kl_euler[i]);
    fmt::print("{:10.2f} {:12.4f} {:12.4g}\n", r.pitch_deg[i], r.kl_so3[i], r.kl_euler[i]);
  }
  std::string csv2 = "period_s,rotation_error_so3_deg,rotation_error_euler_deg\n";
  fmt::print("{:>10} {:>14} {:>14}   rotation error after 1 s at constant rate\n", "period",
             "SO(3) [deg]", "Euler [deg]");
  for (std::size_t i = 0; i < r.period_s.size(); ++i) {
    csv2 +=
        fmt::format("{},{:.6e},{:.6e}\n", r.period_s[i], r.error_so3_deg[i], r.error_euler_deg[i]);
    fmt::print("{:10.3f} {:14.3e} {:14.3e}\n", r.period_s[i], r.error_so3_deg[i],
               r.error_euler_deg[i]);
  }
  PlotOptions kl;
  kl.title = "KL divergence of the propagated covariance against Monte Carlo";
  kl.x_label = "relative pitch reached in the 1 s interval [deg]";
  kl.y_label = "KL divergence";
  kl.log_y = true;
  PlotOptions ie;
  ie.title = "Rotation integration error after 1 s at constant angular velocity";
  ie.x_label = "sampling period [s]";
  ie.y_label = "error [deg]";
  ie.log_x = ie.log_y = true;
  std::vector<double> so3_floor;  // SO(3) is exact: show rounding level on the log axis
  for (double e : r.error_so3_deg) so3_floor.push_back(std::max(e, 1e-14));
  nlohmann::ordered_json j;
  j["experiment"] = "euler";
  j["runs_per_pitch"] = o.params.runs;
  j["pitch_deg"] = r.pitch_deg;
  j["kl_so3"] = r.kl_so3;
  std::vector<double> kl_e;
  for (double v : r.kl_euler) kl_e.push_back(std::isfinite(v) ? v : -1.0);
  j["kl_euler"] = kl_e;
  j["kl_euler_note"] = "-1 marks a covariance that is not finite or not positive definite";
  j["period_s"] = r.period_s;
  j["rotation_error_so3_deg"] = r.error_so3_deg;
  j["rotation_error_euler_deg"] = r.error_euler_deg;
  writeFileAtomically(o.out + "/euler_kl.csv", csv);
  writeFileAtomically(o.out + "/euler_integration.csv", csv2);
  writeFileAtomically(o.out + "/euler_kl.svg",
                      svgLinePlot({{"SO(3)", r.pitch_deg, r.kl_so3, false, 0},
                                   {"Euler angles", r.pitch_deg, r.kl_euler, false, 1}},
                                  kl));
  writeFileAtomically(o.out + "/euler_integration.svg",
                      svgLinePlot({{"SO(3)", r.period_s, so3_floor, false, 0},
                                   {"Euler angles", r.period_s, r.error_euler_deg, false, 1}},
                                  ie));
  writeFileAtomically(o.out + "/summary.json", j.dump(2) + "\n");
  fmt::print(
      "wrote {0}/euler_kl.csv, euler_kl.svg, euler_integration.csv, euler_integration.svg, "
      "summary.json\n",
      o.out);
  return 0;
}

}  // namespace

void addExperimentCommand(CLI::App& app, int* exit_code) {
  CLI::App* cmd = app.add_subcommand("experiment", "Reproduce one of the paper's evaluations.");
  cmd->require_subcommand(1);
  auto o = std::make_shared<PreintegrationExperimentOptions>();
  CLI::App* pre = cmd->add_subcommand(
      "preintegration",
      "Preintegrate a simulated IMU stream between keyframes and check each prediction and "
      "its covariance against the simulated truth (mean NEES of the 9-D residual).");
  pre->add_option("--duration", o->duration_s, "simulated duration [s]")
      ->check(CLI::Range(1.0, 3600.0))
      ->capture_default_str();
  pre->add_option("--keyframe-interval", o->keyframe_interval_s, "[s]")
      ->check(CLI::Range(0.01, 10.0))
      ->capture_default_str();
  pre->add_option("--imu-rate", o->imu_rate_hz, "[Hz]")
      ->check(CLI::Range(10.0, 10000.0))
      ->capture_default_str();
  pre->add_option("--seed", o->seed, "random seed")->capture_default_str();
  pre->add_flag("--quiet", o->quiet, "print only the summary");
  pre->callback([o, exit_code] { *exit_code = runPreintegrationExperiment(*o); });

  auto b = std::make_shared<BiasCorrectionOptions>();
  CLI::App* bc = cmd->add_subcommand(
      "bias-correction",
      "The error of the first-order bias correction against integrating again, as a function "
      "of the size of the bias change (paper Section VIII-A4).");
  bc->add_option("--out", b->out, "output folder")->required();
  bc->add_option("--directions", b->params.directions, "random directions per size")
      ->check(CLI::Range(1, 100000))
      ->capture_default_str();
  bc->add_option("--interval", b->params.interval_s, "preintegration interval [s]")
      ->check(CLI::Range(0.05, 60.0))
      ->capture_default_str();
  bc->add_option("--seed", b->params.seed, "random seed")->capture_default_str();
  bc->callback([b, exit_code] { *exit_code = runBiasCorrection(*b); });

  auto m = std::make_shared<MonteCarloOptions>();
  CLI::App* mc = cmd->add_subcommand(
      "montecarlo",
      "Monte Carlo consistency (paper Section VIII-A2): N runs of the estimator with "
      "independent noise; average pose NEES per keyframe against the chi-square region.");
  mc->add_option("--out", m->out, "output folder")->required();
  mc->add_option("--runs", m->runs, "number of runs")
      ->check(CLI::Range(2, 10000))
      ->capture_default_str();
  mc->add_option("--duration", m->duration_s, "simulated duration [s]")
      ->check(CLI::Range(2.0, 3600.0))
      ->capture_default_str();
  mc->add_option("--threads", m->threads, "worker threads")
      ->check(CLI::Range(1, 64))
      ->capture_default_str();
  mc->add_option("--seed", m->seed, "seed of the first run (run r uses seed + r)")
      ->capture_default_str();
  mc->add_option("--config", m->config_path,
                 "run configuration YAML (as for `mvio run`): its estimator settings "
                 "(vision, prior, isam2, imu.combined_factor) apply; the IMU noise and camera "
                 "are the scenario's");
  mc->callback([m, exit_code] { *exit_code = runMonteCarloExperiment(*m); });

  auto fo = std::make_shared<FaultOptions>();
  CLI::App* fa = cmd->add_subcommand(
      "faults",
      "Fault injection (issue 7): the rendered sequence with dropped IMU samples and frames, "
      "repeated or out-of-order timestamps, NaN readings, black, blurred and frozen frames, "
      "camera-IMU time offsets, a 3 g shock, a runaway bias, a 30 s static start and pure "
      "rotation, each checked against its expected outcome. "
      "Exit 1 if any case did not behave as expected.");
  fa->add_option("--out", fo->out, "output folder (faults.csv, summary.json)");
  fa->add_option("--duration", fo->duration_s,
                 "rendered sequence length [s] (static_start_30s and pure_rotation have their "
                 "own: 45 s and 25 s)")
      ->check(CLI::Range(8.0, 600.0))
      ->capture_default_str();
  fa->add_option("--only", fo->only, "run only these cases (names as in the table)");
  fa->add_option("--seed", fo->seed, "random seed")->capture_default_str();
  fa->callback([fo, exit_code] { *exit_code = runFaultExperiment(*fo); });

  auto bo = std::make_shared<BiasExperimentOptions>();
  CLI::App* bi = cmd->add_subcommand(
      "bias",
      "Bias estimation (paper Section VIII-A3): estimated against true gyro and "
      "accelerometer biases over time, from a zero initial guess.");
  bi->add_option("--out", bo->out, "output folder")->required();
  bi->add_option("--duration", bo->duration_s, "simulated duration [s]")
      ->check(CLI::Range(2.0, 3600.0))
      ->capture_default_str();
  bi->add_option("--seed", bo->seed, "random seed")->capture_default_str();
  bi->callback([bo, exit_code] { *exit_code = runBiasExperiment(*bo); });

  auto eo = std::make_shared<EulerOptions>();
  CLI::App* eu = cmd->add_subcommand(
      "euler",
      "SO(3) against Euler-angle preintegration (Knowl 8): covariance consistency "
      "(KL divergence vs Monte Carlo) near gimbal lock, and integration error against "
      "the sampling period.");
  eu->add_option("--out", eo->out, "output folder")->required();
  eu->add_option("--runs", eo->params.runs, "Monte Carlo runs per pitch")
      ->check(CLI::Range(50, 1000000))
      ->capture_default_str();
  eu->add_option("--seed", eo->params.seed, "random seed")->capture_default_str();
  eu->callback([eo, exit_code] { *exit_code = runEulerExperiment(*eo); });

  addSequencesCommand(cmd, exit_code);
}

}  // namespace mvio::app
