#pragma once
/// The run configuration: every parameter of the estimator and of reading a recording, in
/// one YAML file with sections. Values in force = the defaults here, then the dataset's own
/// calibration (IMU noise from sensor.yaml when imu.use_dataset_noise), then the YAML file,
/// then command-line options. Unknown keys, wrong types and out-of-range values are
/// InputErrors naming the file, line and key. `mvio run --print-config` prints the values in
/// force in the same format, so its output is a valid configuration file.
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
  DatasetOptions dataset;
  /// A new keyframe every this many camera frames (simulated sequence, known association).
  int keyframe_every_frames = 10;
  /// Recordings: the front-end, keyframe selection and initialisation (the estimator part
  /// of `pipeline.estimator` is ignored: `estimator` above is used).
  PipelineParams pipeline;
};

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
