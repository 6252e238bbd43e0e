// mvio experiment preintegration: preintegrates a simulated IMU stream (the paper's noise,
// Knowl 10) between keyframes and compares each prediction with the simulated truth, with
// the NEES of the residual against the preintegrated covariance as a consistency check.
#include <chrono>
#include <cmath>
#include <iostream>

#include <fmt/format.h>

#include <mvio/imu/preintegration.h>
#include <mvio/sim/imu_simulator.h>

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
}

}  // namespace mvio::app
