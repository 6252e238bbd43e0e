#pragma once
// What `mvio run --out DIR` writes, for the simulated sequence and for recordings alike:
// trajectory.tum and states.csv (the estimate of each keyframe when it was made),
// trajectory_smoothed.tum and states_smoothed.csv (the final estimate of every keyframe),
// config.yaml (the configuration in force), and, when ground truth is present,
// groundtruth.csv, metrics.json and report.html. Every file is written whole or not at all.
// An interrupted run (SIGINT / SIGTERM) writes the same files for the part it processed.
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include <mvio/eval/trajectory_eval.h>
#include <mvio/io/trajectory_io.h>

namespace mvio::app {

struct FrameTiming {
  Timestamp t_ns = 0;
  std::optional<double> frontend_ms;  ///< none with known data association
  std::optional<double> backend_ms;   ///< keyframes only
};

struct RunRecord {
  std::string title;   ///< e.g. "mvio run: built-in simulated sequence"
  std::string source;  ///< dataset folder or "simulated"
  Trajectory online;   ///< estimate at each frame (or keyframe), when it was made
  Trajectory smoothed;      ///< final estimate of every keyframe
  Trajectory ground_truth;  ///< empty if there is none
  std::vector<FrameTiming> timing;
  double data_duration_s = 0.0;  ///< seconds of sensor data processed
  /// The run was stopped by a signal before the end of its data: everything here covers the
  /// data up to processed_until_ns, and the ground truth is cut there too (plus one sample,
  /// so that the last estimate can still be interpolated against it).
  bool interrupted = false;
  Timestamp start_ns = 0;            ///< the first frame's time
  Timestamp processed_until_ns = 0;  ///< the last frame (or keyframe) processed
  double wall_s = 0.0;               ///< processing time for all of it
  std::string config_yaml;           ///< formatRunConfig of the values in force
  /// The estimate is anchored in the ground truth's frame (a simulation started from the
  /// true state): the NEES is then evaluated without alignment, since an alignment fitted
  /// to the errors would move the well-known first poses away from the truth.
  bool anchored_in_ground_truth_frame = false;
  nlohmann::json extra = nlohmann::json::object();  ///< more metrics (merged into metrics.json)
};

struct RunSummary {
  std::optional<eval::EvalResult> online, smoothed;
  std::optional<eval::NeesResult> nees;  ///< of the online estimate
  nlohmann::json metrics;
};

/// Below this distance travelled [m] an error is not quoted as a percentage of it (a rig at
/// rest moves centimetres, and 1 cm of error would read as tens of percent).
inline constexpr double kMinDistanceForPercentM = 1.0;
/// "0.39% of 42.9 m", or "over 0.03 m" below kMinDistanceForPercentM.
std::string percentOfDistance(double error_m, double distance_m);

/// Evaluates the run against its ground truth (if any) with `alignment`, and writes the
/// files into `out_dir` when it is non-empty.
RunSummary finishRun(const RunRecord& run, eval::Alignment alignment, const std::string& out_dir);

}  // namespace mvio::app
