#pragma once
/// The run configuration: every parameter of the estimator and of reading a recording, in
/// one YAML file with sections. Values in force = the defaults here, then the dataset's own
/// calibration (IMU noise from sensor.yaml when imu.use_dataset_noise), then the YAML file,
/// then command-line options. Unknown keys, wrong types and out-of-range values are
/// InputErrors naming the file, line and key. `mvio run --print-config` prints the values in
/// force in the same format, so its output is a valid configuration file.
#include <optional>
#include <string>

#include <mvio/io/dataset.h>
#include <mvio/pipeline/estimator.h>
#include <mvio/pipeline/vio_pipeline.h>

namespace mvio {

struct RunConfig {
  EstimatorParams estimator;
  /// Reprojection error above which a landmark's factor is refused [px] (converted to
  /// normalised units with the camera's focal length).
  double max_reprojection_error_px = 5.0;
  /// Take the IMU noise densities from the dataset's sensor.yaml (or Kalibr IMU YAML) when it
  /// has one; otherwise the imu section is used.
  bool use_dataset_imu_noise = true;
  /// Recordings only (simulated and rendered sequences know their noise exactly): the
  /// accelerometer's white noise density and bias random walk used are these multiples of
  /// the stated ones (the dataset's, or the imu section's). A density measured on a still
  /// IMU (datasheet, Allan variance) understates the error of a keyframe interval in flight:
  /// on EuRoC MH_05 the velocity increments over 0.1-0.2 s differ from the ground truth's by
  /// 5-10 times what the stated 0.002 m/s^2/sqrt(Hz) predicts (rotor vibration; Kalibr's own
  /// example for this IMU, the ADIS16448, states 0.01). With the white noise raised, the
  /// bias random walk EuRoC states (0.003 m/s^3/sqrt(Hz); Kalibr's example for the same IMU
  /// 0.0002) lets the scale of the smoothed trajectory drift, hence the lower walk. The
  /// scales were chosen over the development set (four full-length EuRoC replays and MH_05:
  /// docs/benchmarks.md, "The development set"); 1 and 1 use the stated noise.
  double accel_noise_scale = 8.0;
  double accel_random_walk_scale = 0.25;
  DatasetOptions dataset;
  /// A new keyframe every this many camera frames (simulated sequence, known association).
  int keyframe_every_frames = 10;
  /// Recordings: the front-end, keyframe selection and initialisation (the estimator part
  /// of `pipeline.estimator` is ignored: `estimator` above is used).
  PipelineParams pipeline;
};

/// The stated IMU noise of a recording: the dataset's densities when it has them and
/// `config.use_dataset_imu_noise`, else `config.estimator.imu`'s. Gravity is always the
/// configuration's.
ImuParams statedImuParams(const RunConfig& config, const std::optional<ImuParams>& dataset);
/// The IMU noise the estimator uses on a recording: the stated noise with the accelerometer
/// scales applied.
ImuParams recordingImuParams(const RunConfig& config, const std::optional<ImuParams>& dataset);

/// The pipeline parameters for a camera with this focal length [px] and extrinsic.
PipelineParams pipelineParamsFrom(const RunConfig& config, double focal_length_px,
                                  const Pose3& T_b_c);

/// Reads a configuration file on top of `base`. InputError (file, line, key) for unknown keys,
/// wrong types, out-of-range values, or a file that is not YAML.
RunConfig loadRunConfig(const std::string& path, const RunConfig& base = {});

/// The configuration as a commented YAML document (units and meaning of every key), readable
/// by loadRunConfig.
std::string formatRunConfig(const RunConfig& config);

/// The estimator parameters for a camera with this focal length [px]: `config.estimator`
/// with the outlier gate converted to normalised units.
EstimatorParams estimatorParamsFrom(const RunConfig& config, double focal_length_px);

}  // namespace mvio
