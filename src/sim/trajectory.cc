#include <cmath>

#include <mvio/sim/trajectory.h>

namespace mvio::sim {

void eulerZyxKinematics(const Vec3& angles, const Vec3& rates, SO3* R_w_b, Vec3* omega_b) {
  const double r = angles.x(), p = angles.y(), y = angles.z();
  const double sr = std::sin(r), cr = std::cos(r), sp = std::sin(p), cp = std::cos(p);
  const Mat3 R = (Eigen::AngleAxisd(y, Vec3::UnitZ()) * Eigen::AngleAxisd(p, Vec3::UnitY()) *
                  Eigen::AngleAxisd(r, Vec3::UnitX()))
                     .toRotationMatrix();
  *R_w_b = SO3::fromMatrix(R);
  // omega_b = E'(angles) rates for R = Rz(yaw) Ry(pitch) Rx(roll).
  *omega_b = Vec3(rates.x() - sp * rates.z(), cr * rates.y() + sr * cp * rates.z(),
                  -sr * rates.y() + cr * cp * rates.z());
}

TrajectorySample CircleTrajectory::at(double t) const {
  const CircleParams& q = p_;
  const double th = q.rate * t;
  const double c = std::cos(th), s = std::sin(th);
  const double hf = q.height_frequency;
  const Vec3 p(q.radius * c, q.radius * s, q.height + q.height_amplitude * std::sin(hf * t));
  const Vec3 v(-q.radius * q.rate * s, q.radius * q.rate * c,
               q.height_amplitude * hf * std::cos(hf * t));
  const Vec3 a(-q.radius * q.rate * q.rate * c, -q.radius * q.rate * q.rate * s,
               -q.height_amplitude * hf * hf * std::sin(hf * t));

  const Vec3 angles(q.roll_amplitude * std::sin(q.roll_frequency * t),
                    q.pitch_amplitude * std::sin(q.pitch_frequency * t),
                    th + M_PI / 2.0 + q.yaw_amplitude * std::sin(q.yaw_frequency * t));
  const Vec3 rates(q.roll_amplitude * q.roll_frequency * std::cos(q.roll_frequency * t),
                   q.pitch_amplitude * q.pitch_frequency * std::cos(q.pitch_frequency * t),
                   q.rate + q.yaw_amplitude * q.yaw_frequency * std::cos(q.yaw_frequency * t));
  SO3 R;
  Vec3 omega_b;
  eulerZyxKinematics(angles, rates, &R, &omega_b);
  return {NavState(R, p, v), a, omega_b};
}

}  // namespace mvio::sim
