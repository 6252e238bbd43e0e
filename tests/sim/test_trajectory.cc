// The trajectories beyond the circle (trajectory.h): the smooth steps they are built from,
// the time warp (a static start) and the turn in place (pure rotation). Their analytic
// velocity, acceleration and angular rate must be the derivatives of their position and
// orientation, or the simulated IMU would contradict the rendered images: each is checked
// against central finite differences over the whole trajectory, transitions included.
#include <algorithm>
#include <cmath>
#include <memory>

#include <gtest/gtest.h>

#include <mvio/core/assert.h>
#include <mvio/sim/imu_simulator.h>
#include <mvio/sim/trajectory.h>
#include <mvio/sim/vio_scenario.h>

namespace mvio::sim {
namespace {

/// Central differences of position, velocity and orientation against the analytic
/// derivatives at t: velocity (from position), acceleration (from velocity and, second
/// difference, from position) and the body rate (Log(R(t-h)^T R(t+h)) / 2h).
void expectDerivativesMatch(const Trajectory& traj, double t) {
  // First differences: truncation h^2 f''' / 6 below 1e-8 even for the fastest turns,
  // rounding eps |p| / h ~ 1e-11.
  constexpr double h = 2e-5;
  constexpr double h2 = 1e-3;  // second difference: rounding eps |p| / h2^2 ~ 1e-9
  const TrajectorySample x = traj.at(t);
  const TrajectorySample a = traj.at(t - h), b = traj.at(t + h);
  const Vec3 v_fd = (b.state.position() - a.state.position()) / (2.0 * h);
  const Vec3 acc_fd = (b.state.velocity() - a.state.velocity()) / (2.0 * h);
  const Vec3 acc_fd2 = (traj.at(t + h2).state.position() - 2.0 * x.state.position() +
                        traj.at(t - h2).state.position()) /
                       (h2 * h2);
  const Vec3 omega_fd =
      logMap(a.state.rotation().matrix().transpose() * b.state.rotation().matrix()) / (2.0 * h);
  EXPECT_LT((x.state.velocity() - v_fd).norm(), 1e-7) << "velocity at t = " << t;
  EXPECT_LT((x.acc_w - acc_fd).norm(), 1e-7) << "acceleration (from v) at t = " << t;
  EXPECT_LT((x.acc_w - acc_fd2).norm(), 1e-5) << "acceleration (from p) at t = " << t;
  // Log(R_a^T R_b) / 2h is the mean rate over [t - h, t + h] (the rotation's own midpoint
  // rule): exact to O(h^2) for a smooth rate.
  EXPECT_LT((x.omega_b - omega_fd).norm(), 1e-7) << "body rate at t = " << t;
}

void expectDerivativesMatchOver(const Trajectory& traj, double from, double to) {
  // A step of 37 ms, not a divisor of the steps' times, so that points fall inside every
  // transition and near its ends.
  for (double t = from; t <= to; t += 0.037) expectDerivativesMatch(traj, t);
}

TEST(SmoothSteps, HoldsLevelsAndMovesBetweenThemContinuouslyToTheSecondDerivative) {
  SmoothSteps f(1.0);
  f.step(2.0, 1.5, -0.5).step(5.0, 0.5, 3.0);
  EXPECT_EQ(f.at(0.0).f, 1.0);
  EXPECT_EQ(f.at(1.999).f, 1.0);
  EXPECT_EQ(f.at(4.0).f, -0.5);
  EXPECT_EQ(f.at(7.0).f, 3.0);
  EXPECT_NEAR(f.at(2.75).f, 0.25, 1e-15);  // the smoothstep's middle: the mean of the levels
  for (double knot : {2.0, 3.5, 5.0, 5.5}) {
    const auto l = f.at(knot - 1e-9), r = f.at(knot + 1e-9);
    EXPECT_NEAR(l.f, r.f, 1e-7) << knot;
    EXPECT_NEAR(l.df, r.df, 1e-6) << knot;
    EXPECT_NEAR(l.ddf, r.ddf, 1e-4) << knot;  // the third derivative jumps, not the second
    EXPECT_NEAR(r.df, 0.0, 1e-6) << knot;
  }
  // Derivatives and the integral against differences and quadrature.
  constexpr double h = 1e-5;
  double quad = 0.0;
  const double dt = 1e-4;
  for (double t = 0.0; t < 6.0 - 1e-12; t += dt) {
    quad += dt * f.at(t + 0.5 * dt).f;  // midpoint rule
    // Not within 2h of a knot, where the third derivative jumps (a difference of the first
    // derivative across it is off by h |f'''| / 2).
    const bool near_knot = std::min({std::abs(t - 2.0), std::abs(t - 3.5), std::abs(t - 5.0),
                                     std::abs(t - 5.5)}) < 2 * h;
    if (std::fmod(t, 0.01) < dt && !near_knot) {
      EXPECT_NEAR(f.at(t).df, (f.at(t + h).f - f.at(t - h).f) / (2 * h), 1e-6) << t;
      EXPECT_NEAR(f.at(t).ddf, (f.at(t + h).df - f.at(t - h).df) / (2 * h), 1e-4) << t;
      EXPECT_NEAR(f.integral(t + dt), quad, 1e-7) << t;
    }
  }
  EXPECT_DOUBLE_EQ(f.integral(-2.0), -2.0);
}

TEST(SmoothSteps, RefusesOverlappingOrInstantSteps) {
  SmoothSteps f;
  f.step(1.0, 1.0, 1.0);
  EXPECT_THROW(f.step(1.5, 1.0, 0.0), InvariantError);
  EXPECT_THROW(f.step(3.0, 0.0, 0.0), InvariantError);
  EXPECT_THROW(SmoothSteps().step(-1.0, 1.0, 0.0), InvariantError);
}

TEST(TimeWarpedTrajectory, ATimeWarpWithUnitPaceIsTheBase) {
  const auto circle = std::make_shared<CircleTrajectory>();
  const TimeWarpedTrajectory same(circle, SmoothSteps(1.0));
  for (double t : {0.0, 3.3, 17.1}) {
    const TrajectorySample a = circle->at(t), b = same.at(t);
    EXPECT_EQ(a.state.position(), b.state.position());
    EXPECT_EQ(a.state.velocity(), b.state.velocity());
    EXPECT_EQ(a.acc_w, b.acc_w);
    EXPECT_EQ(a.omega_b, b.omega_b);
  }
}

TEST(StaticStartTrajectory, IsExactlyAtRestThenDepartsSmoothly) {
  const CircleParams circle;
  const auto traj = staticStartTrajectory(circle, 30.0, 3.0);
  const TrajectorySample start = CircleTrajectory(circle).at(0.0);
  for (double t = 0.0; t <= 30.0; t += 0.005) {
    const TrajectorySample x = traj->at(t);
    ASSERT_EQ(x.state.position(), start.state.position()) << t;
    ASSERT_EQ(x.state.rotation().matrix(), start.state.rotation().matrix()) << t;
    ASSERT_EQ(x.state.velocity(), Vec3::Zero()) << t;
    ASSERT_EQ(x.acc_w, Vec3::Zero()) << t;
    ASSERT_EQ(x.omega_b, Vec3::Zero()) << t;
  }
  // The departure and the motion after it.
  expectDerivativesMatchOver(*traj, 29.5, 40.0);
  EXPECT_GT(traj->at(31.5).state.velocity().norm(), 0.3);
  // After the departure it is the circle, late by rest + departure / 2.
  const TrajectorySample late = traj->at(40.0), base = CircleTrajectory(circle).at(40.0 - 31.5);
  EXPECT_LT((late.state.position() - base.state.position()).norm(), 1e-12);
  EXPECT_LT((late.state.velocity() - base.state.velocity()).norm(), 1e-12);
}

TEST(StaticStartTrajectory, TheSimulatedImuReadsOnlyGravityAndBiasWhileAtRest) {
  const CircleParams circle;
  const auto traj = staticStartTrajectory(circle, 5.0, 3.0);
  for (ImuReading reading : {ImuReading::kInstantaneous, ImuReading::kIntervalConsistent}) {
    ImuSimOptions o;
    o.duration_s = 6.0;
    o.reading = reading;
    o.initial_bias = ImuBias(Vec3(0.01, -0.02, 0.03), Vec3(0.1, 0.2, -0.3));
    const SimulatedImu imu = simulateImu(*traj, o);
    const Vec3 f_rest = traj->at(0.0).state.rotation().matrix().transpose() * -o.params.gravity_w;
    int at_rest = 0;
    for (const ImuSample& m : imu.samples) {
      if (nsToSeconds(m.t_ns) >= 5.0) break;  // the departure
      EXPECT_LT((m.omega_b - o.initial_bias.gyro()).norm(), 1e-15) << m.t_ns;
      EXPECT_LT((m.acc_b - o.initial_bias.acc() - f_rest).norm(), 1e-12) << m.t_ns;
      ++at_rest;
    }
    EXPECT_EQ(at_rest, 1000);
  }
}

TEST(PureRotationTrajectory, TurnsInPlaceWithAnalyticRatesAndMovesOn) {
  const CircleParams circle;
  const PureRotationParams r;
  const auto traj = pureRotationTrajectory(circle, r);
  expectDerivativesMatchOver(*traj, 0.0, r.restEnd() + r.stop_s + 3.0);

  // At rest: exactly the same position, no velocity or acceleration; the rate is the
  // turn's alone, about the body's z axis.
  const Vec3 p_rest = traj->at(r.restStart()).state.position();
  double max_rate = 0.0, max_yaw = 0.0, min_yaw = 0.0;
  const SO3 R0 = traj->at(r.restStart()).state.rotation();
  for (double t = r.restStart(); t <= r.restEnd(); t += 0.005) {
    const TrajectorySample x = traj->at(t);
    ASSERT_EQ(x.state.position(), p_rest) << t;
    ASSERT_EQ(x.state.velocity(), Vec3::Zero()) << t;
    ASSERT_EQ(x.acc_w, Vec3::Zero()) << t;
    EXPECT_NEAR(x.omega_b.x(), 0.0, 1e-15);
    EXPECT_NEAR(x.omega_b.y(), 0.0, 1e-15);
    max_rate = std::max(max_rate, std::abs(x.omega_b.z()));
    const Vec3 turn = (R0.inverse() * x.state.rotation()).log();
    EXPECT_NEAR(turn.head<2>().norm(), 0.0, 1e-12);
    max_yaw = std::max(max_yaw, turn.z());
    min_yaw = std::min(min_yaw, turn.z());
  }
  EXPECT_NEAR(max_yaw, r.amplitude, 1e-3);
  EXPECT_NEAR(min_yaw, -r.amplitude, 1e-3);
  // The fastest leg: 2 amplitude over across_s, at the smoothstep's peak slope of 15/8.
  EXPECT_NEAR(max_rate, 15.0 / 8.0 * 2.0 * r.amplitude / r.across_s, 1e-3);
  // Before the stop it is the circle; after the turn it moves on.
  const TrajectorySample before = traj->at(5.0), base = CircleTrajectory(circle).at(5.0);
  EXPECT_EQ(before.state.position(), base.state.position());
  EXPECT_LT((before.state.rotation().matrix() - base.state.rotation().matrix()).norm(), 1e-15);
  EXPECT_GT(traj->at(r.restEnd() + r.stop_s + 1.0).state.velocity().norm(), 1.0);
}

TEST(TurnedTrajectory, ComposesTheTurnWithAMovingBase) {
  // Both rotating at once (the general case of the composition's rate): the circle, turned.
  SmoothSteps angle;
  angle.step(1.0, 2.0, 1.2).step(3.5, 1.0, -0.4);
  const TurnedTrajectory traj(std::make_shared<CircleTrajectory>(), Vec3(0.3, -0.2, 1.0), angle);
  expectDerivativesMatchOver(traj, 0.0, 6.0);
}

TEST(VioScenario, ACustomCircleGivesTheDefaultScenario) {
  VioScenarioParams p;
  p.duration_s = 2.0;
  p.num_landmarks = 50;
  const VioScenario a = makeVioScenario(p);
  p.custom_trajectory = std::make_shared<CircleTrajectory>(p.trajectory);
  const VioScenario b = makeVioScenario(p);
  ASSERT_EQ(a.imu.samples.size(), b.imu.samples.size());
  for (std::size_t k = 0; k < a.imu.samples.size(); ++k) {
    ASSERT_EQ(a.imu.samples[k].omega_b, b.imu.samples[k].omega_b);
    ASSERT_EQ(a.imu.samples[k].acc_b, b.imu.samples[k].acc_b);
  }
  ASSERT_EQ(a.frames.size(), b.frames.size());
  EXPECT_EQ(a.frames.back().observations.size(), b.frames.back().observations.size());
}

TEST(VioScenario, AStaticStartScenarioStandsStill) {
  VioScenarioParams p;
  p.duration_s = 4.0;
  p.num_landmarks = 50;
  p.custom_trajectory = staticStartTrajectory(p.trajectory, 3.0);
  const VioScenario s = makeVioScenario(p);
  EXPECT_EQ(s.truth(0).position(), s.truth(secondsToNs(3.0)).position());
  EXPECT_EQ(s.truth(secondsToNs(2.0)).velocity(), Vec3::Zero());
  EXPECT_GT(s.truth(secondsToNs(4.0)).velocity().norm(), 0.05);
  EXPECT_LT(s.distanceTravelled(), 0.2);
}

}  // namespace
}  // namespace mvio::sim
