#pragma once
/// The paper's Monte Carlo consistency experiment (Section VIII-A2, Knowl 10): N runs of the
/// estimator on the simulated scenario with independent sensor noise (same trajectory and
/// scene), the average NEES of the 6-D pose error per keyframe against the two-sided
/// chi-square acceptance region, and the error statistics over time.
#include <functional>
#include <vector>

#include <mvio/pipeline/sim_runner.h>

namespace mvio {

struct MonteCarloParams {
  int runs = 50;
  sim::VioScenarioParams scenario;
  EstimatorParams estimator;  ///< T_b_c, noise and focal length are taken from the scenario
  double alpha = 0.025;       ///< each tail of the acceptance region
  int threads = 2;
};

struct MonteCarloResult {
  std::vector<double> t_s;              ///< keyframe times
  std::vector<double> nees_mean;        ///< average NEES over the runs, per keyframe
  std::vector<double> position_rmse_m;  ///< over the runs, per keyframe (online)
  std::vector<double> rotation_rmse_deg;
  std::vector<double> roll_pitch_rmse_deg;  ///< the world-frame x-y part of the rotation error
  std::vector<double> yaw_rmse_deg;         ///< its z part
  std::vector<double> run_online_position_rmse_m, run_smoothed_position_rmse_m;
  std::vector<double> run_online_rotation_rmse_deg, run_smoothed_rotation_rmse_deg;
  std::vector<double> backend_ms_median_per_run;
  double nees_low = 0.0, nees_high = 0.0;  ///< acceptance region of the average NEES
  double fraction_inside = 0.0;            ///< keyframes whose average NEES is inside it
  double wall_s = 0.0;
};

/// chi-square quantile (Wilson-Hilferty; relative error below 1e-3 for k >= 30).
double chiSquareQuantile(double p, double dof);

MonteCarloResult runMonteCarlo(const MonteCarloParams& params,
                               const std::function<void(int done, int total)>& progress = {});

}  // namespace mvio
