#include <algorithm>
#include <cmath>
#include <random>
#include <utility>

#include <mvio/sim/vio_scenario.h>

namespace mvio::sim {

ImuBias VioScenario::trueBias(Timestamp t_ns) const {
  auto it = std::upper_bound(imu.samples.begin(), imu.samples.end(), t_ns,
                             [](Timestamp t, const ImuSample& s) { return t < s.t_ns; });
  const std::size_t k =
      it == imu.samples.begin() ? 0 : static_cast<std::size_t>(it - imu.samples.begin()) - 1;
  return imu.true_bias[k];
}

double VioScenario::distanceTravelled() const {
  double d = 0.0;
  Vec3 prev = trajectory->at(0.0).state.position();
  for (double t = 0.01; t <= params.duration_s + 1e-9; t += 0.01) {
    const Vec3 p = trajectory->at(t).state.position();
    d += (p - prev).norm();
    prev = p;
  }
  return d;
}

VioScenario makeVioScenario(const VioScenarioParams& p) {
  std::shared_ptr<const Trajectory> motion =
      p.custom_trajectory ? p.custom_trajectory : std::make_shared<CircleTrajectory>(p.trajectory);
  VioScenario s{p, std::move(motion), {}, {}, {}, {}};
  ImuSimOptions o;
  o.rate_hz = p.imu_rate_hz;
  o.duration_s = p.duration_s;
  o.params = p.imu;
  o.add_noise = true;
  o.bias_random_walk = true;
  o.initial_bias = p.initial_bias;
  o.seed = p.seed;
  o.reading = p.imu_reading;
  s.imu = simulateImu(*s.trajectory, o);

  Mat3 R_b_c;
  R_b_c << 0, 0, 1, -1, 0, 0, 0, -1, 0;
  s.T_b_c = Pose3(SO3::fromMatrix(R_b_c), Vec3(0.05, 0.0, 0.02));

  std::mt19937_64 scene_rng(p.landmark_seed * 7919 + 13);
  std::uniform_real_distribution<double> u01(0.0, 1.0);
  std::normal_distribution<double> n01(0.0, 1.0);
  for (int i = 0; i < p.num_landmarks; ++i) {
    const double a = 2.0 * M_PI * u01(scene_rng);
    if (i % 5 == 4) {  // the floor, inside the room
      const double r = p.room_radius * std::sqrt(u01(scene_rng));
      s.landmarks.emplace_back(r * std::cos(a), r * std::sin(a), 0.0);
    } else {  // the wall
      const double r = p.room_radius + 0.3 * n01(scene_rng);
      s.landmarks.emplace_back(r * std::cos(a), r * std::sin(a), 4.0 * u01(scene_rng));
    }
  }
  std::mt19937_64 rng(p.seed * 104729 + 7);  // pixel noise

  const auto period = static_cast<Timestamp>(std::llround(1e9 / p.camera_rate_hz));
  std::vector<std::int64_t> last_frame(s.landmarks.size(), -2);
  std::vector<std::uint64_t> track(s.landmarks.size(), 0);
  std::uint64_t next_track = 0;
  std::int64_t frame_index = 0;
  for (Timestamp t = 0; nsToSeconds(t) <= p.duration_s + 1e-9; t += period, ++frame_index) {
    CameraFrame f;
    f.t_ns = t;
    const Pose3 T_w_c = s.truth(t).pose() * s.T_b_c;
    const Mat3 R_c_w = T_w_c.rotation().matrix().transpose();
    for (std::size_t l = 0; l < s.landmarks.size(); ++l) {
      const Vec3 q = R_c_w * (s.landmarks[l] - T_w_c.translation());
      if (q.z() < 0.3 || q.norm() > 30.0) continue;
      Observation ob;
      ob.landmark = l;
      ob.uv = Vec2(p.focal * q.x() / q.z() + p.cx, p.focal * q.y() / q.z() + p.cy);
      if (ob.uv.x() < 0 || ob.uv.y() < 0 || ob.uv.x() >= p.width || ob.uv.y() >= p.height) {
        continue;
      }
      if (last_frame[l] != frame_index - 1) track[l] = next_track++;
      last_frame[l] = frame_index;
      ob.track = track[l];
      // In a fixed order (v, then u: as g++ evaluated the arguments), the same with every
      // compiler.
      const double nv = n01(rng), nu = n01(rng);
      ob.uv += p.pixel_sigma * Vec2(nu, nv);
      ob.xy = Vec2((ob.uv.x() - p.cx) / p.focal, (ob.uv.y() - p.cy) / p.focal);
      f.observations.push_back(ob);
    }
    s.frames.push_back(std::move(f));
  }
  return s;
}

}  // namespace mvio::sim
