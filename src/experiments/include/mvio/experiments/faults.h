#pragma once
/// Fault injection on the rendered synthetic sequence (issue 7): the sensor streams of the
/// rendered scenario with one fault applied, fed to the image pipeline (VioPipeline) the way
/// an application on a robot would: each input the pipeline refuses (InputError) is counted
/// and skipped, anything else that escapes is a crash. Every frame's output is checked for
/// non-finite values, and the estimate is scored against the truth.
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <mvio/core/time.h>
#include <mvio/imu/imu_types.h>
#include <mvio/pipeline/vio_pipeline.h>
#include <mvio/sim/vio_scenario.h>

namespace mvio {

/// The streams a fault edits. Frame k is rendered at the camera's true pose at
/// `render_t_ns[k]` and handed to the pipeline stamped `t_ns[k]`; `edit[k]` changes its image.
struct SensorStreams {
  std::vector<ImuSample> imu;
  std::vector<Timestamp> t_ns;
  std::vector<Timestamp> render_t_ns;
  /// kRepeat: the previous frame's image again, byte for byte (a stalled camera driver).
  enum class ImageEdit { kNone, kBlack, kBlur, kRepeat };
  std::vector<ImageEdit> edit;
};

struct FaultCase {
  std::string name;         ///< a short identifier (e.g. "imu_gap_0.5s")
  std::string description;  ///< what is done to the streams
  std::string expected;     ///< the behaviour the case requires
  std::function<void(SensorStreams&)> apply;
  /// The required outcome: the run may re-initialise, the ATE (SE(3)-aligned, over the
  /// frames after the last re-initialisation) must stay below this [m], and at least this
  /// many inputs must have been refused.
  double max_ate_m = 1.0;
  int min_refused = 0;
  /// If not empty: one of the pipeline's events at or after `event_after_s` must contain
  /// this (e.g. "diverged" after the fault's onset).
  std::string required_event;
  /// A trajectory after the last re-initialisation is required (false where the fault may
  /// leave the pipeline re-initialising until the end).
  bool needs_trajectory = true;
  double event_after_s = 0.0;
  /// At most this many re-initialisations (-1: any), and no "diverged" event unless
  /// required: a false alarm fails the case.
  int max_reinitializations = -1;
  /// The motion, if not the circle of the run's scenario (a static start, pure rotation:
  /// sim::VioScenarioParams::custom_trajectory), and the sequence's length if not the run's
  /// (0) [s].
  std::shared_ptr<const sim::Trajectory> trajectory = nullptr;
  double duration_s = 0.0;
  /// An interval [rest_from_s, rest_to_s) in which the true body position is at rest (a
  /// static start, a turn in place); empty if rest_to_s <= rest_from_s. Over the frames
  /// estimated in it, the estimated position may move at most max_rest_drift_m from the first
  /// of them and the estimated speed stay below max_rest_speed.
  double rest_from_s = 0.0;
  double rest_to_s = 0.0;
  double max_rest_drift_m = 1e9;  ///< [m]
  /// ... and the final (smoothed) estimates of the keyframes in it at most this far from the
  /// first of them [m]: the estimate of the rest itself, where the online positions also
  /// carry the smoother's corrections of what came before.
  double max_rest_drift_smoothed_m = 1e9;
  double max_rest_speed = 1e9;    ///< [m/s]
  /// At most this many seconds of data before the first initialisation (< 0: no bound).
  double max_initialized_after_s = -1.0;
};

struct FaultOutcome {
  std::string name;
  bool crashed = false;  ///< an exception other than a refused input escaped
  std::string crash_message;
  int frames = 0;
  int frames_estimated = 0;    ///< frames with an initialised estimate
  int non_finite_outputs = 0;  ///< frames whose estimate held a NaN or infinity
  int refused_inputs = 0;      ///< IMU samples and frames refused with InputError
  std::vector<std::string> refused_messages;  ///< the first few
  int reinitializations = 0;
  std::vector<std::string> events;  ///< the pipeline's events ("initialised ...", ...)
  std::vector<double> event_t_s;     ///< their times
  double max_output_speed = 0.0;     ///< the largest estimated speed handed out [m/s]
  std::optional<double> initialized_after_s;
  std::string initialization;  ///< the first "initialised: ..." event
  int keyframes = 0;           ///< frames the pipeline made keyframes (all initialisations)
  /// Over the frames estimated in the case's rest interval (if it has one): how many, how
  /// many of them keyframes, the largest distance of the estimated position from the first
  /// of them [m], the largest estimated speed [m/s], and the median number of features.
  int rest_frames = 0;
  int rest_keyframes = 0;
  double rest_drift_m = 0.0;
  double rest_drift_smoothed_m = 0.0;  ///< the same for the smoothed keyframes [m]
  double rest_max_speed = 0.0;
  int rest_median_features = 0;
  std::optional<double> ate_m;  ///< SE(3)-aligned, frames after the last re-initialisation
  double distance_m = 0.0;
  double wall_s = 0.0;
  bool passed = false;  ///< no crash, no non-finite output, ATE and refusals as required
  std::string verdict;  ///< why it passed or failed
};

struct FaultRunParams {
  sim::VioScenarioParams scenario;  ///< the rendered sequence (duration, seed)
  PipelineParams pipeline;          ///< T_b_c and the camera are set from the scenario
};

/// The default parameters: a 20 s rendered sequence and the pipeline's defaults.
FaultRunParams defaultFaultRunParams(double duration_s = 20.0);

/// The faults of issue 7 that act on the sensor streams of the rendered sequence, placed at
/// fractions of a sequence of `duration_s` seconds (after the initialisation at about 2 s),
/// then the two that need their own motion and length: `static_start_30s` (30 s at rest,
/// then 15 s of motion) and `pure_rotation` (25 s).
std::vector<FaultCase> standardFaultCases(double duration_s);

/// A static start: `rest_s` seconds exactly at rest at the circle's first pose (the IMU
/// reads gravity, bias and noise only; the image is still), then a smooth departure (3 s)
/// onto the circle, `moving_s` seconds in all after the rest. The expected outcome (with
/// thresholds measured for rest_s = 30, moving_s = 15 and for the short variant of the tests)
/// is in docs/robustness.md.
FaultCase staticStartCase(double rest_s, double moving_s);

/// Stop and go: the circle, then the body slows to rest over 2 s at `stop_at_s`, stays
/// exactly at rest for `rest_s` (a landing, a rig put down), and moves on for `moving_s`
/// after speeding up again over 2 s. Expected: no re-initialisation, the zero-velocity
/// updates hold the smoothed keyframes within 1 cm while at rest (the online positions
/// within 0.1 m), and the motion starts again without a jump.
FaultCase stopAndGoCase(double stop_at_s, double rest_s, double moving_s);

/// Pure rotation: the circle, then the body comes to rest and turns in place (a yaw swing,
/// sim::PureRotationParams), then moves on; `duration_s` in all.
FaultCase pureRotationCase(const sim::PureRotationParams& rotation, double duration_s);

/// Runs one case (or no fault, for `FaultCase{}` with an empty `apply`), judged by
/// judgeFaultOutcome.
FaultOutcome runFaultCase(const FaultRunParams& params, const FaultCase& fault);

/// Sets `passed` and `verdict` of an outcome against the case's requirements.
void judgeFaultOutcome(const FaultCase& fault, FaultOutcome* outcome);

}  // namespace mvio
