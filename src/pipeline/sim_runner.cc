#include <algorithm>
#include <chrono>
#include <cmath>
#include <random>

#include <mvio/core/random.h>
#include <mvio/pipeline/sim_runner.h>

namespace mvio {
namespace {

double rms(const std::vector<KeyframeError>& v, double KeyframeError::*field) {
  double s = 0.0;
  for (const auto& e : v) s += e.*field * e.*field;
  return v.empty() ? 0.0 : std::sqrt(s / static_cast<double>(v.size()));
}

double percentile(std::vector<double> v, double q) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  return v[static_cast<std::size_t>(q * static_cast<double>(v.size() - 1))];
}

}  // namespace

std::pair<NavState, ImuBias> samplePriorMean(const sim::VioScenario& sc, const EstimatorParams& p) {
  const Timestamp t0 = sc.frames.front().t_ns;
  const NavState x = sc.truth(t0);
  const ImuBias b = sc.trueBias(t0);
  // Its own stream, so the sensor noise of a seed is unchanged.
  std::mt19937_64 rng(sc.params.seed * 0x9E3779B97F4A7C15ULL + 0x51ED);
  std::normal_distribution<double> n01;
  const auto draw = [&](double sigma) -> Vec3 { return sigma * normal3ZYX(rng, n01); };
  Vec9 d;
  d << draw(p.prior_rotation_sigma), draw(p.prior_position_sigma), draw(p.prior_velocity_sigma);
  const Vec3 dbg = draw(p.prior_gyro_bias_sigma), dba = draw(p.prior_accel_bias_sigma);
  return {x.retract(d), ImuBias(b.gyro() + dbg, b.acc() + dba)};
}

KeyframeError scoreKeyframe(const KeyframeEstimate& e, const sim::VioScenario& sc) {
  const NavState t = sc.truth(e.t_ns);
  KeyframeError k;
  k.t_ns = e.t_ns;
  k.position_m = (e.T_w_b.translation() - t.position()).norm();
  k.rotation_deg = e.T_w_b.rotation().local(t.rotation()).norm() * 180.0 / M_PI;
  const Vec6 err = poseError(e.T_w_b, t.pose());
  k.nees = err.dot(e.pose_covariance.ldlt().solve(err));
  return k;
}

EstimatorParams estimatorParamsFor(const sim::VioScenario& sc, EstimatorParams base) {
  base.imu = sc.params.imu;
  base.T_b_c = sc.T_b_c;
  base.pixel_sigma = sc.params.pixel_sigma;
  base.focal_length = sc.params.focal;
  base.triangulation.max_reprojection_error = 5.0 * sc.params.pixel_sigma / sc.params.focal;
  return base;
}

Vec6 poseError(const Pose3& estimate, const Pose3& truth) {
  Vec6 e;
  e << estimate.rotation().local(truth.rotation()),
      estimate.rotation().matrix().transpose() * (truth.translation() - estimate.translation());
  return e;
}

std::vector<VisualObservation> visualObservations(const sim::CameraFrame& frame) {
  std::vector<VisualObservation> obs;
  obs.reserve(frame.observations.size());
  for (const auto& o : frame.observations) obs.push_back({o.track, o.xy});
  return obs;
}

Trajectory scenarioGroundTruth(const sim::VioScenario& sc) {
  Trajectory gt;
  gt.reserve(sc.imu.samples.size());
  for (std::size_t k = 0; k < sc.imu.samples.size(); ++k) {
    TrajectoryState g;
    g.t_ns = sc.imu.samples[k].t_ns;
    const NavState x = sc.truth(g.t_ns);
    g.T_w_b = x.pose();
    g.has_velocity_bias = true;
    g.v_w = x.velocity();
    g.bias = sc.imu.true_bias[k];
    gt.push_back(g);
  }
  return gt;
}

bool feedScenario(Estimator& est, const sim::VioScenario& sc, int keyframe_every,
                  const std::function<void(KeyframeEstimate&&)>& on_keyframe,
                  const std::atomic<bool>* stop) {
  std::size_t k = 0;
  const auto every = static_cast<std::size_t>(keyframe_every);
  for (std::size_t f = every; f < sc.frames.size(); f += every) {
    if (stop && stop->load()) return false;
    const sim::CameraFrame& fr = sc.frames[f];
    while (k < sc.imu.samples.size() && sc.imu.samples[k].t_ns <= fr.t_ns) {
      est.addImu(sc.imu.samples[k++]);
    }
    on_keyframe(est.addKeyframe(fr.t_ns, visualObservations(fr)));
  }
  return true;
}

SimRunResult runSimulatedSequence(const sim::VioScenario& sc, const EstimatorParams& params,
                                  int keyframe_every,
                                  const std::function<void(const KeyframeEstimate&)>& on_keyframe,
                                  bool sample_prior, const std::atomic<bool>* stop) {
  SimRunResult res;
  const auto start = std::chrono::steady_clock::now();
  const auto [x0, b0] = sample_prior ? samplePriorMean(sc, params)
                                     : std::pair{sc.truth(sc.frames.front().t_ns),
                                                 sc.trueBias(sc.frames.front().t_ns)};
  Estimator est(params, sc.frames.front().t_ns, x0, b0);
  est.observeFirst(visualObservations(sc.frames.front()));
  res.online.push_back(est.first());
  std::vector<double> ms;
  res.stopped = !feedScenario(
      est, sc, keyframe_every,
      [&](KeyframeEstimate&& e) {
        ms.push_back(e.update_ms);
        if (on_keyframe) on_keyframe(e);
        res.online.push_back(std::move(e));
      },
      stop);
  res.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  for (std::size_t i = 0; i < est.numKeyframes(); ++i) res.smoothed.push_back(est.estimate(i));
  double nees = 0.0;
  for (const auto& e : res.online) {
    res.online_error.push_back(scoreKeyframe(e, sc));
    nees += res.online_error.back().nees;
  }
  for (const auto& e : res.smoothed) res.smoothed_error.push_back(scoreKeyframe(e, sc));
  res.mean_nees = nees / static_cast<double>(res.online.size());
  res.online_position_rmse_m = rms(res.online_error, &KeyframeError::position_m);
  res.smoothed_position_rmse_m = rms(res.smoothed_error, &KeyframeError::position_m);
  res.online_rotation_rmse_deg = rms(res.online_error, &KeyframeError::rotation_deg);
  res.smoothed_rotation_rmse_deg = rms(res.smoothed_error, &KeyframeError::rotation_deg);
  res.distance_m = sc.distanceTravelled();
  res.backend_ms_median = percentile(ms, 0.5);
  res.backend_ms_p99 = percentile(ms, 0.99);
  const std::size_t q = ms.size() / 4;
  if (q > 0) {
    res.backend_ms_first_quarter = percentile(std::vector<double>(ms.begin(), ms.begin() + q), 0.5);
    res.backend_ms_last_quarter = percentile(std::vector<double>(ms.end() - q, ms.end()), 0.5);
  }
  return res;
}

}  // namespace mvio
