#pragma once
/// Fault injection on the rendered synthetic sequence (issue 7): the sensor streams of the
/// rendered scenario with one fault applied, fed to the image pipeline (VioPipeline) the way
/// an application on a robot would: each input the pipeline refuses (InputError) is counted
/// and skipped, anything else that escapes is a crash. Every frame's output is checked for
/// non-finite values, and the estimate is scored against the truth.
#include <functional>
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
  enum class ImageEdit { kNone, kBlack, kBlur };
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
/// fractions of a sequence of `duration_s` seconds (after the initialisation at about 2 s).
std::vector<FaultCase> standardFaultCases(double duration_s);

/// Runs one case (or no fault, for `FaultCase{}` with an empty `apply`), judged by
/// judgeFaultOutcome.
FaultOutcome runFaultCase(const FaultRunParams& params, const FaultCase& fault);

/// Sets `passed` and `verdict` of an outcome against the case's requirements.
void judgeFaultOutcome(const FaultCase& fault, FaultOutcome* outcome);

}  // namespace mvio
