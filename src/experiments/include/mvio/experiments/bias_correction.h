#pragma once
/// The paper's first-order bias-correction experiment (Section VIII-A4): the error of
/// correcting preintegrated increments for a bias change to first order (Knowl 4), against
/// integrating again with the new bias, as a function of the size of the change.
#include <cstdint>
#include <vector>

#include <mvio/imu/imu_params.h>

namespace mvio {

struct BiasCorrectionParams {
  double interval_s = 1.0;  ///< preintegration interval (a keyframe interval)
  double imu_rate_hz = 200.0;
  int sizes = 13;          ///< bias-change sizes, log-spaced from min_size to max_size
  double min_size = 1e-4;  ///< |db| of the 6-vector [b_g (rad/s), b_a (m/s^2)]
  double max_size = 1e-1;
  int directions = 50;  ///< random directions per size (seeded)
  std::uint64_t seed = 1;
  ImuParams imu = ImuParams::paperSimulation();
};

struct BiasCorrectionRow {
  double size = 0.0;
  // Mean over directions of the error of the first-order correction...
  double rotation_deg = 0.0, velocity_mps = 0.0, position_m = 0.0;
  // ... and of using the increments uncorrected (for scale).
  double uncorrected_rotation_deg = 0.0, uncorrected_velocity_mps = 0.0,
         uncorrected_position_m = 0.0;
};

struct BiasCorrectionResult {
  std::vector<BiasCorrectionRow> rows;
  /// Least-squares slope of log(error) over log(size): 2 for a first-order correction.
  double slope_rotation = 0.0, slope_velocity = 0.0, slope_position = 0.0;
};

BiasCorrectionResult runBiasCorrectionExperiment(const BiasCorrectionParams& p);

}  // namespace mvio
