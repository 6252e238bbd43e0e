#include <fmt/format.h>

#include <mvio/io/euroc_writer.h>
#include <mvio/io/output.h>

namespace mvio {

void writeEurocImu(const std::string& path, const std::vector<ImuSample>& samples) {
  std::string s =
      "#timestamp [ns],w_RS_S_x [rad s^-1],w_RS_S_y [rad s^-1],w_RS_S_z [rad s^-1],"
      "a_RS_S_x [m s^-2],a_RS_S_y [m s^-2],a_RS_S_z [m s^-2]\n";
  s.reserve(s.size() + samples.size() * 140);
  for (const ImuSample& m : samples) {
    s += fmt::format("{},{:.17g},{:.17g},{:.17g},{:.17g},{:.17g},{:.17g}\n", m.t_ns, m.omega_b.x(),
                     m.omega_b.y(), m.omega_b.z(), m.acc_b.x(), m.acc_b.y(), m.acc_b.z());
  }
  writeFileAtomically(path, s);
}

void writeEurocGroundTruth(const std::string& path, const std::vector<GroundTruthState>& states) {
  std::string s =
      "#timestamp, p_RS_R_x [m], p_RS_R_y [m], p_RS_R_z [m], q_RS_w [], q_RS_x [], q_RS_y [], "
      "q_RS_z [], v_RS_R_x [m s^-1], v_RS_R_y [m s^-1], v_RS_R_z [m s^-1], "
      "b_w_RS_S_x [rad s^-1], b_w_RS_S_y [rad s^-1], b_w_RS_S_z [rad s^-1], "
      "b_a_RS_S_x [m s^-2], b_a_RS_S_y [m s^-2], b_a_RS_S_z [m s^-2]\n";
  for (const GroundTruthState& g : states) {
    const Eigen::Quaterniond q = g.T_w_b.rotation().quaternion();
    const Vec3& p = g.T_w_b.translation();
    s += fmt::format("{},{:.17g},{:.17g},{:.17g},{:.17g},{:.17g},{:.17g},{:.17g},", g.t_ns, p.x(),
                     p.y(), p.z(), q.w(), q.x(), q.y(), q.z());
    s += fmt::format("{:.17g},{:.17g},{:.17g},{:.17g},{:.17g},{:.17g},{:.17g},{:.17g},{:.17g}\n",
                     g.v_w.x(), g.v_w.y(), g.v_w.z(), g.bias.gyro().x(), g.bias.gyro().y(),
                     g.bias.gyro().z(), g.bias.acc().x(), g.bias.acc().y(), g.bias.acc().z());
  }
  writeFileAtomically(path, s);
}

void writeImuSensorYaml(const std::string& path, const ImuParams& p, double rate_hz) {
  writeFileAtomically(
      path, fmt::format("%YAML:1.0\nsensor_type: imu\ncomment: mvio simulated IMU\n"
                        "T_BS:\n  cols: 4\n  rows: 4\n  data: [1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, "
                        "0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0]\n"
                        "rate_hz: {}\n"
                        "gyroscope_noise_density: {:.17g}     # [ rad / s / sqrt(Hz) ]\n"
                        "gyroscope_random_walk: {:.17g}       # [ rad / s^2 / sqrt(Hz) ]\n"
                        "accelerometer_noise_density: {:.17g} # [ m / s^2 / sqrt(Hz) ]\n"
                        "accelerometer_random_walk: {:.17g}   # [ m / s^3 / sqrt(Hz) ]\n",
                        rate_hz, p.gyro_noise_density, p.gyro_random_walk, p.accel_noise_density,
                        p.accel_random_walk));
}

}  // namespace mvio
