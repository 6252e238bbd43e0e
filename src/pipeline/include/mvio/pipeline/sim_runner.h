#pragma once
/// Runs the estimator on a simulated sequence (known data association, keyframes every
/// `keyframe_every` camera frames) and scores it against the simulated truth.
#include <atomic>
#include <functional>
#include <utility>
#include <vector>

#include <mvio/io/trajectory_io.h>
#include <mvio/pipeline/estimator.h>
#include <mvio/sim/vio_scenario.h>

namespace mvio {

struct KeyframeError {
  Timestamp t_ns = 0;
  double position_m = 0.0;    ///< |p_est - p_true|
  double rotation_deg = 0.0;  ///< |Log(R_est^T R_true)|
  double nees = 0.0;          ///< 6-D pose NEES (Knowl 10) against the marginal covariance
};

struct SimRunResult {
  std::vector<KeyframeEstimate> online;    ///< each keyframe as estimated when it was added
  std::vector<KeyframeEstimate> smoothed;  ///< the final estimate of every keyframe
  std::vector<KeyframeError> online_error;
  std::vector<KeyframeError> smoothed_error;
  double online_position_rmse_m = 0.0, smoothed_position_rmse_m = 0.0;
  double online_rotation_rmse_deg = 0.0, smoothed_rotation_rmse_deg = 0.0;
  double mean_nees = 0.0;  ///< online pose NEES averaged over the keyframes
  double distance_m = 0.0;
  double backend_ms_median = 0.0, backend_ms_p99 = 0.0;
  /// Median back-end time over the first and the last quarter of the keyframes.
  double backend_ms_first_quarter = 0.0, backend_ms_last_quarter = 0.0;
  double wall_s = 0.0;  ///< estimator time for the whole sequence
  /// `*stop` was set before the last keyframe: everything above covers the keyframes up to
  /// online.back() only.
  bool stopped = false;
};

/// The errors of one keyframe estimate against the scenario's truth.
KeyframeError scoreKeyframe(const KeyframeEstimate& estimate, const sim::VioScenario& scenario);

/// `base` with the sensor set-up of the scenario: IMU noise, T_b_c, pixel noise, focal
/// length and the outlier gate (5 pixel sigmas).
EstimatorParams estimatorParamsFor(const sim::VioScenario& scenario, EstimatorParams base = {});

/// The 6-D pose error e with truth = estimate (+) e in the tangent of the covariance
/// (R Exp(dphi), p + R dp): [Log(R_est^T R_true), R_est^T (p_true - p_est)]. Knowl 10 writes
/// the position part as R_est^T (p_est - p_true); that flips the sign of the rotation-position
/// cross-covariance and so changes the NEES of a correlated estimate (docs/conventions.md).
Vec6 poseError(const Pose3& estimate, const Pose3& truth);

/// A simulated frame's observations as the estimator takes them (landmark = track id).
std::vector<VisualObservation> visualObservations(const sim::CameraFrame& frame);

/// The scenario's truth (pose, velocity, bias) at every IMU sample, as a ground-truth
/// trajectory for eval::evaluate.
Trajectory scenarioGroundTruth(const sim::VioScenario& scenario);

/// The prior mean of a run: the true first state and bias perturbed by one draw from the
/// prior covariance of `params` (seeded by the scenario's seed, on a stream of its own). A
/// prior centred on the truth would have zero error against a nonzero covariance, and the
/// NEES of the first seconds would read low for that reason alone.
std::pair<NavState, ImuBias> samplePriorMean(const sim::VioScenario& scenario,
                                             const EstimatorParams& params);

/// Feeds the scenario to `est`, which starts at its first frame (observeFirst done): the IMU
/// samples, and a keyframe every `keyframe_every` frames whose estimate goes to
/// `on_keyframe`. `stop` is read before each keyframe; returns false if it ended the feed.
bool feedScenario(Estimator& est, const sim::VioScenario& scenario, int keyframe_every,
                  const std::function<void(KeyframeEstimate&&)>& on_keyframe,
                  const std::atomic<bool>* stop = nullptr);

/// Runs the estimator over the scenario with a keyframe every `keyframe_every` frames. The
/// prior mean is samplePriorMean() unless `sample_prior` is false (then the truth). `stop`
/// (e.g. set by a signal handler) is read before each keyframe: once it is true the run ends
/// there and the result covers the keyframes processed so far (`stopped`).
SimRunResult runSimulatedSequence(
    const sim::VioScenario& scenario, const EstimatorParams& params, int keyframe_every = 10,
    const std::function<void(const KeyframeEstimate&)>& on_keyframe = {}, bool sample_prior = true,
    const std::atomic<bool>* stop = nullptr);

}  // namespace mvio
