#pragma once
/// Writers for the EuRoC / ASL layout (the inverse of io/euroc.h): every file is written
/// whole or not at all. Timestamps in ns, quaternions (w, x, y, z), full double precision.
#include <string>
#include <vector>

#include <mvio/io/euroc.h>

namespace mvio {

/// mav0/imu0/data.csv with the EuRoC header.
void writeEurocImu(const std::string& path, const std::vector<ImuSample>& samples);
/// mav0/state_groundtruth_estimate0/data.csv (17 columns).
void writeEurocGroundTruth(const std::string& path, const std::vector<GroundTruthState>& states);
/// mav0/imu0/sensor.yaml with the noise densities (readable by readImuSensorYaml).
void writeImuSensorYaml(const std::string& path, const ImuParams& params, double rate_hz);

}  // namespace mvio
