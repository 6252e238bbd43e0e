// mvio preintegrate: preintegrate an EuRoC imu0/data.csv over [T0, T1) and print JSON.
#include <iostream>
#include <optional>
#include <string>
#include <vector>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include <mvio/core/error.h>
#include <mvio/imu/preintegration.h>
#include <mvio/io/euroc.h>

#include "commands.h"

namespace mvio::app {
namespace {

struct PreintegrateOptions {
  std::string imu_path;
  std::int64_t t0 = 0;
  std::int64_t t1 = 0;
  std::vector<double> bias_gyro{0.0, 0.0, 0.0};
  std::vector<double> bias_acc{0.0, 0.0, 0.0};
  std::optional<double> gyro_noise;
  std::optional<double> acc_noise;
  std::vector<double> gravity{0.0, 0.0, -9.81};
};

Vec3 toVec3(const std::vector<double>& v) { return Vec3(v[0], v[1], v[2]); }

nlohmann::ordered_json rowMajor(const MatX& m) {
  nlohmann::ordered_json a = nlohmann::ordered_json::array();
  for (Eigen::Index r = 0; r < m.rows(); ++r) {
    for (Eigen::Index c = 0; c < m.cols(); ++c) a.push_back(m(r, c));
  }
  return a;
}

int runPreintegrate(const PreintegrateOptions& o) {
  if (o.t1 <= o.t0) {
    throw InputError("--to", 0, "", fmt::format("T1 = {} must be after T0 = {}", o.t1, o.t0));
  }
  ImuParams params;
  params.gravity_w = toVec3(o.gravity);
  std::string gyro_source = "--gyro-noise", acc_source = "--acc-noise";
  if (!o.gyro_noise || !o.acc_noise) {
    const std::optional<std::string> yaml = sensorYamlBeside(o.imu_path);
    if (!yaml) {
      throw InputError(o.imu_path, 0, "",
                       "no sensor.yaml beside the IMU file to take noise densities from; "
                       "give --gyro-noise and --acc-noise");
    }
    params = readImuSensorYaml(*yaml, params);
    if (!o.gyro_noise) gyro_source = *yaml;
    if (!o.acc_noise) acc_source = *yaml;
  }
  if (o.gyro_noise) params.gyro_noise_density = *o.gyro_noise;
  if (o.acc_noise) params.accel_noise_density = *o.acc_noise;
  params.validateOrThrow("mvio preintegrate");

  const std::vector<ImuSample> samples = readEurocImu(o.imu_path);
  const ImuBias bias(toVec3(o.bias_gyro), toVec3(o.bias_acc));
  PreintegratedImu pim(params, bias);
  for (std::size_t k = 0; k < samples.size() && samples[k].t_ns < o.t1; ++k) {
    if (samples[k].t_ns < o.t0) continue;
    if (k + 1 == samples.size()) {
      throw InputError(o.imu_path, 0, "timestamp",
                       fmt::format("sample at {} ns is the last one: no next sample to give its "
                                   "interval (T1 = {} is past the end of the file)",
                                   samples[k].t_ns, o.t1));
    }
    pim.integrate(samples[k].omega_b, samples[k].acc_b,
                  nsToSeconds(samples[k + 1].t_ns - samples[k].t_ns));
  }
  if (pim.numSamples() == 0) {
    throw InputError(o.imu_path, 0, "timestamp",
                     fmt::format("no IMU sample in [{}, {}) ns (file covers [{}, {}])", o.t0, o.t1,
                                 samples.front().t_ns, samples.back().t_ns));
  }

  nlohmann::ordered_json j;
  j["num_samples"] = pim.numSamples();
  j["dt"] = pim.dt();
  j["delta_R"] = rowMajor(pim.deltaR());
  j["delta_v"] = rowMajor(pim.deltaV().transpose());
  j["delta_p"] = rowMajor(pim.deltaP().transpose());
  j["covariance"] = rowMajor(pim.covariance());
  j["covariance_order"] = {"dphi", "dv", "dp"};
  j["J_R_bg"] = rowMajor(pim.J_R_bg());
  j["J_v_bg"] = rowMajor(pim.J_v_bg());
  j["J_v_ba"] = rowMajor(pim.J_v_ba());
  j["J_p_bg"] = rowMajor(pim.J_p_bg());
  j["J_p_ba"] = rowMajor(pim.J_p_ba());
  j["bias_gyro"] = o.bias_gyro;
  j["bias_acc"] = o.bias_acc;
  j["gravity"] = o.gravity;
  j["gyro_noise_density"] = params.gyro_noise_density;
  j["accel_noise_density"] = params.accel_noise_density;
  j["gyro_noise_source"] = gyro_source;
  j["accel_noise_source"] = acc_source;
  std::cout << j.dump(2) << '\n';
  return 0;
}

}  // namespace

void addPreintegrateCommand(CLI::App& app, int* exit_code) {
  auto o = std::make_shared<PreintegrateOptions>();
  CLI::App* cmd = app.add_subcommand(
      "preintegrate",
      "Preintegrate an EuRoC imu0/data.csv over [T0, T1) and print the increments, their 9x9 "
      "covariance (order [dphi, dv, dp]) and the bias Jacobians as JSON. Every sample k with "
      "T0 <= t_k < T1 is held over dt = t_(k+1) - t_k.");
  cmd->add_option("--imu", o->imu_path, "EuRoC IMU CSV (mav0/imu0/data.csv)")
      ->required()
      ->check(CLI::ExistingFile);
  cmd->add_option("--from", o->t0, "T0, a timestamp of the file [ns]")->required();
  cmd->add_option("--to", o->t1, "T1 [ns]")->required();
  cmd->add_option("--bias-gyro", o->bias_gyro, "gyro bias X,Y,Z [rad/s]")
      ->delimiter(',')
      ->expected(3);
  cmd->add_option("--bias-acc", o->bias_acc, "accelerometer bias X,Y,Z [m/s^2]")
      ->delimiter(',')
      ->expected(3);
  cmd->add_option("--gyro-noise", o->gyro_noise,
                  "gyro noise density [rad/(s sqrt(Hz))]; default: imu0/sensor.yaml");
  cmd->add_option("--acc-noise", o->acc_noise,
                  "accelerometer noise density [m/(s^2 sqrt(Hz))]; default: imu0/sensor.yaml");
  cmd->add_option("--gravity", o->gravity, "gravity in the world frame X,Y,Z [m/s^2]")
      ->delimiter(',')
      ->expected(3)
      ->capture_default_str();
  cmd->callback([o, exit_code] { *exit_code = runPreintegrate(*o); });
}

}  // namespace mvio::app
