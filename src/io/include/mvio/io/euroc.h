#pragma once
/// Readers for the EuRoC / ASL folder format (mav0/<sensor>/data.csv, sensor.yaml).
/// Quaternions in EuRoC files are (w, x, y, z); timestamps are int64 nanoseconds.
#include <optional>
#include <string>
#include <vector>

#include <mvio/geometry/nav_state.h>
#include <mvio/imu/imu_params.h>
#include <mvio/imu/imu_types.h>

namespace mvio {

/// imu0/data.csv: t [ns], w_x, w_y, w_z [rad/s], a_x, a_y, a_z [m/s^2]. Timestamps must
/// strictly increase; InputError (file, line, field) for any malformed, truncated,
/// non-finite or out-of-order row, or for a file with no samples.
std::vector<ImuSample> readEurocImu(const std::string& path);

/// One row of state_groundtruth_estimate0/data.csv: the body pose, velocity and biases.
struct GroundTruthState {
  Timestamp t_ns = 0;
  Pose3 T_w_b;
  Vec3 v_w = Vec3::Zero();
  ImuBias bias;
};

/// state_groundtruth_estimate0/data.csv (17 columns: t, p xyz, q wxyz, v xyz, b_g xyz,
/// b_a xyz). Quaternions must have unit norm to 1e-3 (they are then normalised).
std::vector<GroundTruthState> readEurocGroundTruth(const std::string& path);

/// Noise densities from an EuRoC / Kalibr imu0/sensor.yaml (gyroscope_noise_density,
/// accelerometer_noise_density, gyroscope_random_walk, accelerometer_random_walk); the other
/// fields of `base` (gravity) are kept. InputError naming the file and key when a key is
/// missing or not a positive number.
ImuParams readImuSensorYaml(const std::string& path, const ImuParams& base = ImuParams());

/// The sensor.yaml beside an imu0/data.csv, if there is one.
std::optional<std::string> sensorYamlBeside(const std::string& data_csv_path);

}  // namespace mvio
