#include <algorithm>
#include <chrono>
#include <cmath>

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
      estimate.rotation().matrix().transpose() * (estimate.translation() - truth.translation());
  return e;
}

SimRunResult runSimulatedSequence(const sim::VioScenario& sc, const EstimatorParams& params,
                                  int keyframe_every,
                                  const std::function<void(const KeyframeEstimate&)>& on_keyframe) {
  SimRunResult res;
  const auto start = std::chrono::steady_clock::now();
  Estimator est(params, sc.frames.front().t_ns, sc.truth(sc.frames.front().t_ns),
                sc.trueBias(sc.frames.front().t_ns));
  res.online.push_back(est.first());
  std::size_t k = 0;
  std::vector<double> ms;
  for (std::size_t f = keyframe_every; f < sc.frames.size(); f += keyframe_every) {
    const sim::CameraFrame& fr = sc.frames[f];
    while (k < sc.imu.samples.size() && sc.imu.samples[k].t_ns <= fr.t_ns) {
      est.addImu(sc.imu.samples[k++]);
    }
    std::vector<VisualObservation> obs;
    obs.reserve(fr.observations.size());
    for (const auto& o : fr.observations) obs.push_back({o.track, o.xy});
    KeyframeEstimate e = est.addKeyframe(fr.t_ns, obs);
    ms.push_back(e.update_ms);
    if (on_keyframe) on_keyframe(e);
    res.online.push_back(std::move(e));
  }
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
