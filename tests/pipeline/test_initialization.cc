// Initialisation: the static start against a synthetic IMU at rest, and the in-flight
// visual-inertial alignment on the simulated scenario (known data association) against its
// truth, with a gyro bias large enough that ignoring it would fail.
#include <random>

#include <gtest/gtest.h>

#include <mvio/core/random.h>
#include <mvio/pipeline/initialization.h>
#include <mvio/pipeline/sim_runner.h>

namespace mvio {
namespace {

double angleDeg(const Vec3& a, const Vec3& b) {
  return std::acos(std::clamp(a.normalized().dot(b.normalized()), -1.0, 1.0)) * 180.0 / M_PI;
}

std::vector<ImuSample> imuAtRest(const SO3& R_w_b, const Vec3& bg, int n, double noise,
                                 std::uint64_t seed, const Vec3& shake = Vec3::Zero()) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> n01;
  std::vector<ImuSample> imu;
  const Vec3 f = R_w_b.matrix().transpose() * Vec3(0, 0, 9.81);
  for (int k = 0; k < n; ++k) {
    ImuSample s;
    s.t_ns = 1'000'000'000LL + 5'000'000LL * k;
    const Vec3 wobble = shake * std::sin(0.3 * k);
    const auto randn3 = [&] { return normal3ZYX(rng, n01); };
    const Vec3 nw = randn3();
    s.omega_b = bg + wobble + noise * nw;
    s.acc_b = f + 10.0 * wobble + 10 * noise * randn3();
    imu.push_back(s);
  }
  return imu;
}

TEST(StaticInit, RecoversGravityDirectionAndGyroBias) {
  const SO3 R = SO3::exp(Vec3(0.2, -0.35, 1.1));
  const Vec3 bg(0.004, -0.021, 0.0125);
  const auto imu = imuAtRest(R, bg, 400, 0.002, 3);
  std::string why;
  const auto s = staticInitialize(imu, ImuParams(), {}, &why);
  ASSERT_TRUE(s.has_value()) << why;
  EXPECT_EQ(s->method, "static");
  // Gravity in the body frame: estimated against true.
  const Vec3 g_true = R.matrix().transpose() * Vec3(0, 0, -1);
  const Vec3 g_est = s->x.rotation().matrix().transpose() * Vec3(0, 0, -1);
  EXPECT_LT(angleDeg(g_est, g_true), 0.05);
  // 200 samples of 0.002 rad/s noise: the mean is good to 0.00014 (1 sigma).
  EXPECT_LT((s->bias.gyro() - bg).norm(), 7e-4);
  EXPECT_EQ(s->x.velocity().norm(), 0.0);
  EXPECT_EQ(s->t_ns, imu.back().t_ns);
}

TEST(StaticInit, RefusesMotionAndShortWindows) {
  std::string why;
  const auto moving = imuAtRest(SO3(), Vec3::Zero(), 400, 0.002, 4, Vec3(0.6, 0.0, 0.3));
  EXPECT_FALSE(staticInitialize(moving, ImuParams(), {}, &why).has_value());
  EXPECT_NE(why.find("moving"), std::string::npos) << why;
  const auto short_window = imuAtRest(SO3(), Vec3::Zero(), 50, 0.002, 5);
  EXPECT_FALSE(staticInitialize(short_window, ImuParams(), {}, &why).has_value());
  EXPECT_NE(why.find("window"), std::string::npos) << why;
}

struct AlignmentCase {
  sim::VioScenario sc;
  std::vector<WindowKeyframe> window;
  EstimatorParams params;
};

AlignmentCase makeCase(const Vec3& gyro_bias, int keyframes, int every, double pixel_sigma) {
  sim::VioScenarioParams p;
  p.pixel_sigma = pixel_sigma;
  p.duration_s = 4.0;
  p.initial_bias = ImuBias(gyro_bias, Vec3(0.05, -0.04, 0.03));
  AlignmentCase c{sim::makeVioScenario(p), {}, {}};
  c.params = estimatorParamsFor(c.sc);
  for (int k = 0; k < keyframes; ++k) {
    const auto& f = c.sc.frames[static_cast<std::size_t>(k * every + 4)];
    WindowKeyframe w;
    w.t_ns = f.t_ns;
    w.observations = visualObservations(f);
    c.window.push_back(std::move(w));
  }
  return c;
}

TEST(VisualInertialAlignment, RecoversVelocityGravityScaleAndGyroBias) {
  const Vec3 bg(0.02, -0.03, 0.08);  // MH_05's gyro bias is about 0.08 rad/s about z
  // 10 keyframes over 2.25 s. With the paper's simulated IMU (10 times EuRoC's accelerometer
  // noise) and this gentle circle, 1.35 s leave the scale 17% short even after the
  // refinement: the data do not hold it yet (the refined reprojection error is at the noise).
  const AlignmentCase c = makeCase(bg, 10, 5, 1.0);
  const AlignmentResult r = alignVisualInertial(c.window, c.sc.imu.samples, c.params);
  ASSERT_TRUE(r.ok) << r.why;
  ASSERT_EQ(r.states.size(), c.window.size());
  const NavState t0 = c.sc.truth(c.window.front().t_ns);
  const NavState& e0 = r.states.front();
  // Gravity seen from body 0.
  const Vec3 g = Vec3(0, 0, -1);
  EXPECT_LT(
      angleDeg(e0.rotation().matrix().transpose() * g, t0.rotation().matrix().transpose() * g),
      0.5);
  for (std::size_t k = 0; k < r.states.size(); ++k) {
    const NavState tk = c.sc.truth(c.window[k].t_ns);
    // Velocity and displacement in body 0's frame (yaw and origin are free).
    const Vec3 v_e = e0.rotation().matrix().transpose() * r.states[k].velocity();
    const Vec3 v_t = t0.rotation().matrix().transpose() * tk.velocity();
    EXPECT_LT((v_e - v_t).norm(), 0.05 + 0.05 * v_t.norm()) << "keyframe " << k;
    const Vec3 d_e = e0.rotation().matrix().transpose() * (r.states[k].position() - e0.position());
    const Vec3 d_t = t0.rotation().matrix().transpose() * (tk.position() - t0.position());
    EXPECT_LT((d_e - d_t).norm(), 0.02 + 0.05 * d_t.norm()) << "keyframe " << k;
  }
  EXPECT_LT((r.biases.back().gyro() - bg).norm(), 0.01) << r.biases.back().gyro().transpose();
  EXPECT_LT(r.median_reprojection_px, 1.5);
  EXPECT_GE(r.landmarks, 25);
}

TEST(VisualInertialAlignment, RefusesAWindowWithoutEnoughParallax) {
  // Two keyframes 0.05 s apart cannot show enough parallax: refused, not a wrong answer.
  const AlignmentCase c = makeCase(Vec3::Zero(), 4, 1, 1.0);
  AlignmentParams o;
  o.min_parallax_deg = 5.0;
  const AlignmentResult r = alignVisualInertial(c.window, c.sc.imu.samples, c.params, o);
  EXPECT_FALSE(r.ok);
  EXPECT_NE(r.why.find("landmarks"), std::string::npos) << r.why;
}

}  // namespace
}  // namespace mvio
