#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>

#include <fmt/format.h>
#include <yaml-cpp/yaml.h>

#include <mvio/core/error.h>
#include <mvio/io/csv.h>
#include <mvio/io/euroc.h>

#include "yaml_file.h"

namespace mvio {
namespace {

void checkIncreasing(const CsvReader& csv, Timestamp prev, Timestamp t, bool first) {
  if (first) return;
  if (t == prev) csv.fail(0, fmt::format("duplicate timestamp {}", t));
  if (t < prev) {
    csv.fail(0, fmt::format("timestamp {} goes backwards (previous row {})", t, prev));
  }
}

Vec3 readVec3(const CsvReader& csv, std::size_t first) {
  return Vec3(csv.real(first), csv.real(first + 1), csv.real(first + 2));
}

}  // namespace

std::vector<ImuSample> readEurocImu(const std::string& path) {
  CsvReader csv(path, {"timestamp", "w_x", "w_y", "w_z", "a_x", "a_y", "a_z"});
  std::vector<ImuSample> out;
  while (csv.next()) {
    ImuSample s;
    s.t_ns = csv.integer(0);
    checkIncreasing(csv, out.empty() ? 0 : out.back().t_ns, s.t_ns, out.empty());
    s.omega_b = readVec3(csv, 1);
    s.acc_b = readVec3(csv, 4);
    out.push_back(s);
  }
  if (out.empty()) throw InputError(path, 0, "", "no IMU samples in file");
  return out;
}

std::vector<GroundTruthState> readEurocGroundTruth(const std::string& path) {
  CsvReader csv(path, {"timestamp", "p_x", "p_y", "p_z", "q_w", "q_x", "q_y", "q_z", "v_x", "v_y",
                       "v_z", "bw_x", "bw_y", "bw_z", "ba_x", "ba_y", "ba_z"});
  std::vector<GroundTruthState> out;
  while (csv.next()) {
    GroundTruthState g;
    g.t_ns = csv.integer(0);
    checkIncreasing(csv, out.empty() ? 0 : out.back().t_ns, g.t_ns, out.empty());
    const Vec3 p = readVec3(csv, 1);
    const Eigen::Quaterniond q(csv.real(4), csv.real(5), csv.real(6), csv.real(7));
    if (std::abs(q.norm() - 1.0) > 1e-3) {
      csv.fail(4, fmt::format("quaternion (w, x, y, z) has norm {:.6f}, expected 1", q.norm()));
    }
    g.T_w_b = Pose3(SO3::fromQuaternion(q), p);
    g.v_w = readVec3(csv, 8);
    g.bias = ImuBias(readVec3(csv, 11), readVec3(csv, 14));
    out.push_back(g);
  }
  if (out.empty()) throw InputError(path, 0, "", "no ground-truth rows in file");
  return out;
}

ImuParams readImuSensorYaml(const std::string& path, const ImuParams& base) {
  YAML::Node root = detail::loadYamlFile(path);
  // A Kalibr imu.yaml holds the same keys under "imu0".
  if (!root["gyroscope_noise_density"] && root["imu0"] && root["imu0"].IsMap()) root = root["imu0"];
  ImuParams p = base;
  const auto get = [&](const char* key) {
    const double v = detail::requireDouble(path, root, key);
    if (v <= 0.0) {
      throw InputError(path, detail::lineOf(root[key]), key,
                       fmt::format("must be a finite positive density, got {}", v));
    }
    return v;
  };
  p.gyro_noise_density = get("gyroscope_noise_density");
  p.accel_noise_density = get("accelerometer_noise_density");
  p.gyro_random_walk = get("gyroscope_random_walk");
  p.accel_random_walk = get("accelerometer_random_walk");
  return p;
}

std::optional<std::string> sensorYamlBeside(const std::string& data_csv_path) {
  const auto yaml = std::filesystem::path(data_csv_path).parent_path() / "sensor.yaml";
  if (std::filesystem::is_regular_file(yaml)) return yaml.string();
  return std::nullopt;
}

}  // namespace mvio
