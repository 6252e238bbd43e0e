#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <mutex>
#include <exception>
#include <thread>

#include <mvio/experiments/monte_carlo.h>

namespace mvio {

double chiSquareQuantile(double p, double dof) {
  // z = Phi^-1(p) by bisection on the normal CDF.
  double lo = -10.0, hi = 10.0;
  for (int i = 0; i < 200; ++i) {
    const double mid = 0.5 * (lo + hi);
    (0.5 * std::erfc(-mid / std::sqrt(2.0)) < p ? lo : hi) = mid;
  }
  const double z = 0.5 * (lo + hi);
  const double c = 2.0 / (9.0 * dof);
  return dof * std::pow(1.0 - c + z * std::sqrt(c), 3.0);
}

MonteCarloResult runMonteCarlo(const MonteCarloParams& p,
                               const std::function<void(int, int)>& progress) {
  const auto start = std::chrono::steady_clock::now();
  std::vector<SimRunResult> runs(p.runs);
  std::vector<std::vector<Vec3>> world_rot_err(p.runs);
  std::atomic<int> next{0}, done{0};
  std::mutex mu;
  std::exception_ptr failure;  // the first run that threw; the others stop
  const auto worker = [&] {
    for (int r; (r = next++) < p.runs;) try {
      sim::VioScenarioParams sp = p.scenario;
      sp.seed = p.scenario.seed + static_cast<std::uint64_t>(r);
      const sim::VioScenario sc = sim::makeVioScenario(sp);
      runs[r] = runSimulatedSequence(sc, estimatorParamsFor(sc, p.estimator));
      for (const auto& e : runs[r].online) {
        const NavState t = sc.truth(e.t_ns);
        // World-frame rotation error: Log(R_true R_est^T).
        world_rot_err[r].push_back(
            logMap(t.rotation().matrix() * e.T_w_b.rotation().matrix().transpose()));
      }
      const int d = ++done;
      if (progress) {
        std::lock_guard<std::mutex> lock(mu);
        progress(d, p.runs);
      }
    } catch (...) {
      std::lock_guard<std::mutex> lock(mu);
      if (!failure) failure = std::current_exception();
      next = p.runs;
    }
  };
  std::vector<std::thread> pool;
  for (int i = 0; i < std::max(1, p.threads); ++i) pool.emplace_back(worker);
  for (auto& t : pool) t.join();
  if (failure) std::rethrow_exception(failure);

  MonteCarloResult res;
  const std::size_t K = runs.front().online.size();
  const double n = p.runs;
  res.nees_low = chiSquareQuantile(p.alpha, 6.0 * n) / n;
  res.nees_high = chiSquareQuantile(1.0 - p.alpha, 6.0 * n) / n;
  int inside = 0;
  for (std::size_t k = 0; k < K; ++k) {
    double nees = 0, pos = 0, rot = 0, rp = 0, yaw = 0;
    for (int r = 0; r < p.runs; ++r) {
      const KeyframeError& e = runs[r].online_error[k];
      nees += e.nees;
      pos += e.position_m * e.position_m;
      rot += e.rotation_deg * e.rotation_deg;
      const Vec3 w = world_rot_err[r][k] * 180.0 / M_PI;
      rp += w.head<2>().squaredNorm();
      yaw += w.z() * w.z();
    }
    res.t_s.push_back(nsToSeconds(runs.front().online_error[k].t_ns));
    res.nees_mean.push_back(nees / n);
    res.position_rmse_m.push_back(std::sqrt(pos / n));
    res.rotation_rmse_deg.push_back(std::sqrt(rot / n));
    res.roll_pitch_rmse_deg.push_back(std::sqrt(rp / n));
    res.yaw_rmse_deg.push_back(std::sqrt(yaw / n));
    // The first keyframe is the prior itself (its error is drawn from nothing): leave it out.
    if (k > 0 && res.nees_mean.back() >= res.nees_low && res.nees_mean.back() <= res.nees_high) {
      ++inside;
    }
  }
  res.fraction_inside = K > 1 ? static_cast<double>(inside) / static_cast<double>(K - 1) : 0.0;
  for (const auto& r : runs) {
    res.run_online_position_rmse_m.push_back(r.online_position_rmse_m);
    res.run_smoothed_position_rmse_m.push_back(r.smoothed_position_rmse_m);
    res.run_online_rotation_rmse_deg.push_back(r.online_rotation_rmse_deg);
    res.run_smoothed_rotation_rmse_deg.push_back(r.smoothed_rotation_rmse_deg);
    res.backend_ms_median_per_run.push_back(r.backend_ms_median);
  }
  res.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return res;
}

}  // namespace mvio
