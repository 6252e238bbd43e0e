// On-manifold preintegration (Knowl 2-4): closed-form values, exactness for constant rate,
// the convergence order of the zero-order-hold scheme, zero residual at the truth, the bias
// Jacobians against re-integration, and the first-order bias correction.
#include <cmath>
#include <vector>

#include <gtest/gtest.h>

#include <mvio/core/error.h>
#include <mvio/imu/preintegration.h>
#include <mvio/sim/imu_simulator.h>

#include "testing/numerical.h"

namespace mvio {
namespace {

ImuParams testParams() { return ImuParams::paperSimulation(); }

// Readings of the circle trajectory at `rate_hz` over [0, duration].
std::vector<ImuSample> circleReadings(double rate_hz, double duration, const ImuBias& bias = {}) {
  sim::ImuSimOptions o;
  o.rate_hz = rate_hz;
  o.duration_s = duration;
  o.params = testParams();
  o.initial_bias = bias;
  return sim::simulateImu(sim::CircleTrajectory(), o).samples;
}

PreintegratedImu integrateAll(const std::vector<ImuSample>& s, const ImuBias& bias_hat,
                              std::size_t last = 0) {
  PreintegratedImu pim(testParams(), bias_hat);
  const std::size_t end = last ? last : s.size() - 1;
  for (std::size_t k = 0; k < end; ++k) {
    pim.integrate(s[k].omega_b, s[k].acc_b, nsToSeconds(s[k + 1].t_ns - s[k].t_ns));
  }
  return pim;
}

TEST(Preintegration, StartsAtIdentityAndResetRestoresIt) {
  PreintegratedImu pim(testParams(), ImuBias(Vec3(0.1, 0, 0), Vec3(0, 0.2, 0)));
  EXPECT_EQ(pim.deltaR(), Mat3::Identity());
  EXPECT_EQ(pim.deltaV(), Vec3::Zero());
  EXPECT_EQ(pim.deltaP(), Vec3::Zero());
  EXPECT_EQ(pim.dt(), 0.0);
  EXPECT_EQ(pim.covariance(), Mat9::Zero());
  pim.integrate(Vec3(0.3, 0.2, 0.1), Vec3(1, 2, 3), 0.01);
  EXPECT_NE(pim.deltaV(), Vec3::Zero());
  const ImuBias b2(Vec3(0.01, 0.02, 0.03), Vec3(0.1, 0.2, 0.3));
  pim.reset(b2);
  EXPECT_EQ(pim.deltaR(), Mat3::Identity());
  EXPECT_EQ(pim.deltaV(), Vec3::Zero());
  EXPECT_EQ(pim.covariance(), Mat9::Zero());
  EXPECT_EQ(pim.J_R_bg(), Mat3::Zero());
  EXPECT_EQ(pim.numSamples(), 0);
  EXPECT_EQ(pim.biasHat().vector(), b2.vector());
}

TEST(Preintegration, OneAndTwoStepsHaveClosedFormValues) {
  // a not parallel to w, so that dR a != a and a transposed rotation would show.
  const Vec3 a(0.1, 0.3, -0.2), w(M_PI / 10.0, 0.2, -0.1);
  const double dt = 0.5;
  PreintegratedImu pim(testParams());
  pim.integrate(w, a, dt);
  EXPECT_LT((pim.deltaR() - expMap(w * dt)).norm(), 1e-15);
  EXPECT_LT((pim.deltaV() - a * dt).norm(), 1e-15);
  ASSERT_GT((expMap(w * dt) * a - a).norm(), 0.01);
  EXPECT_LT((pim.deltaP() - 0.5 * a * dt * dt).norm(), 1e-15);
  EXPECT_DOUBLE_EQ(pim.dt(), 0.5);
  pim.integrate(w, a, dt);
  EXPECT_LT((pim.deltaR() - expMap(2.0 * w * dt)).norm(), 1e-15);
  EXPECT_LT((pim.deltaV() - (a * dt + expMap(w * dt) * a * dt)).norm(), 1e-15);
  EXPECT_LT((pim.deltaP() - (0.5 * a * dt * dt + a * dt * dt + 0.5 * expMap(w * dt) * a * dt * dt))
                .norm(),
            1e-15);
  EXPECT_DOUBLE_EQ(pim.dt(), 1.0);
}

TEST(Preintegration, OneStepCovarianceIsTheDiscreteNoiseMappedByB) {
  // From Sigma_ii = 0, one step gives B Sigma_eta B^T (Knowl 3) in closed form.
  const ImuParams p = testParams();
  const Vec3 w(0.3, -0.2, 0.5), a(0.1, 0.2, 9.7);
  const double dt = 0.01;
  PreintegratedImu pim(p);
  pim.integrate(w, a, dt);
  const double sg2 = p.gyro_noise_density * p.gyro_noise_density;
  const double sa2 = p.accel_noise_density * p.accel_noise_density;
  const Mat3 Jr = rightJacobian(w * dt);
  Mat9 expected = Mat9::Zero();
  expected.block<3, 3>(0, 0) = sg2 * dt * Jr * Jr.transpose();
  expected.block<3, 3>(3, 3) = sa2 * dt * Mat3::Identity();
  expected.block<3, 3>(3, 6) = 0.5 * sa2 * dt * dt * Mat3::Identity();
  expected.block<3, 3>(6, 3) = 0.5 * sa2 * dt * dt * Mat3::Identity();
  expected.block<3, 3>(6, 6) = 0.25 * sa2 * dt * dt * dt * Mat3::Identity();
  EXPECT_LT((pim.covariance() - expected).norm(), 1e-12 * expected.norm());
  // A second step: Sigma = A Sigma A^T + B Sigma_eta B^T, with A and B written out densely.
  pim.integrate(w, a, dt);
  const Mat3 dR1 = expMap(w * dt);
  Mat9 A = Mat9::Identity();
  A.block<3, 3>(0, 0) = dR1.transpose();
  A.block<3, 3>(3, 0) = -dR1 * hat(a) * dt;
  A.block<3, 3>(6, 0) = -0.5 * dR1 * hat(a) * dt * dt;
  A.block<3, 3>(6, 3) = dt * Mat3::Identity();
  Eigen::Matrix<double, 9, 6> B = Eigen::Matrix<double, 9, 6>::Zero();
  B.block<3, 3>(0, 0) = Jr * dt;
  B.block<3, 3>(3, 3) = dR1 * dt;
  B.block<3, 3>(6, 3) = 0.5 * dR1 * dt * dt;
  const Mat9 two =
      A * expected * A.transpose() + B * p.discreteMeasurementCovariance(dt) * B.transpose();
  EXPECT_LT((pim.covariance() - two).norm(), 1e-12 * two.norm());
}

TEST(Preintegration, ConstantAngularVelocityIsIntegratedExactly) {
  const Vec3 w(0.9, -1.7, 2.3);  // 3 rad/s: more than a full turn in 3 s
  PreintegratedImu pim(testParams());
  const int n = 3000;
  const double dt = 0.001;
  for (int k = 0; k < n; ++k) pim.integrate(w, Vec3(0.0, 0.0, 9.81), dt);
  EXPECT_LT((pim.deltaR() - expMap(w * (n * dt))).norm(), 1e-12);
}

TEST(Preintegration, PredictionErrorShrinksAtFirstOrderWithTheImuRate) {
  // Readings sampled from a smooth trajectory and held over each interval: the scheme is
  // first order, so doubling the rate halves the error after 1 s.
  const sim::CircleTrajectory traj;
  std::vector<double> pos_err, rot_err;
  for (double rate : {100.0, 200.0, 400.0, 800.0}) {
    const auto s = circleReadings(rate, 1.0);
    const PreintegratedImu pim = integrateAll(s, ImuBias());
    ASSERT_NEAR(pim.dt(), 1.0, 1e-12);
    const NavState pred = pim.predict(traj.at(0.0).state, ImuBias());
    const NavState truth = traj.at(1.0).state;
    pos_err.push_back((pred.position() - truth.position()).norm());
    rot_err.push_back(truth.rotation().local(pred.rotation()).norm());
    std::cout << "rate " << rate << " Hz: position error " << pos_err.back() * 1e3
              << " mm, rotation error " << rot_err.back() * 180 / M_PI << " deg\n";
  }
  for (std::size_t i = 1; i < pos_err.size(); ++i) {
    EXPECT_NEAR(pos_err[i - 1] / pos_err[i], 2.0, 0.1) << "at step " << i;
    EXPECT_NEAR(rot_err[i - 1] / rot_err[i], 2.0, 0.1) << "at step " << i;
  }
  EXPECT_LT(pos_err.back(), 5e-3);
}

// A noise-free discrete ground truth: the exact motion under held readings, with bias.
struct DiscreteTruth {
  std::vector<ImuSample> samples;
  std::vector<NavState> states;
  ImuBias bias;
};

DiscreteTruth discreteTruth(const ImuBias& bias, bool irregular_dt) {
  DiscreteTruth d;
  d.bias = bias;
  d.samples = circleReadings(200.0, 2.0, bias);
  if (irregular_dt) {  // jitter the timestamps by up to +-2 ms
    testing::Random rng(3);
    for (std::size_t k = 1; k < d.samples.size(); ++k) {
      d.samples[k].t_ns += static_cast<Timestamp>(rng.uniform(-2e6, 2e6));
    }
  }
  const sim::CircleTrajectory traj;
  d.states.push_back(traj.at(0.0).state);
  for (std::size_t k = 0; k + 1 < d.samples.size(); ++k) {
    const double dt = nsToSeconds(d.samples[k + 1].t_ns - d.samples[k].t_ns);
    d.states.push_back(
        sim::propagateHeldReading(d.states.back(), d.samples[k].omega_b - bias.gyro(),
                                  d.samples[k].acc_b - bias.acc(), dt, testParams().gravity_w));
  }
  return d;
}

// Interval-consistent simulated readings (sim::ImuReading::kIntervalConsistent) reproduce
// the continuous trajectory's rotation and velocity exactly when held, and its position to
// the trapezoidal rule; instantaneous readings leave a first-order discretisation error.
TEST(Preintegration, IntervalConsistentReadingsReproduceTheContinuousTrajectory) {
  const sim::CircleTrajectory traj;
  const auto residualAfter = [&](sim::ImuReading reading) {
    sim::ImuSimOptions o;
    o.rate_hz = 200.0;
    o.duration_s = 1.0;
    o.params = testParams();
    o.reading = reading;
    const auto s = sim::simulateImu(traj, o).samples;
    PreintegratedImu pim(testParams());
    for (std::size_t k = 0; k + 1 < s.size(); ++k) pim.integrate(s[k].omega_b, s[k].acc_b, 0.005);
    const NavState xi = traj.at(0.0).state, xj = traj.at(nsToSeconds(s.back().t_ns)).state;
    return pim.residual(xi.pose(), xi.velocity(), xj.pose(), xj.velocity(), ImuBias());
  };
  const Vec9 consistent = residualAfter(sim::ImuReading::kIntervalConsistent);
  const Vec9 instantaneous = residualAfter(sim::ImuReading::kInstantaneous);
  EXPECT_LT(consistent.head<6>().norm(), 1e-9) << consistent.transpose();
  EXPECT_LT(consistent.tail<3>().norm(), 1e-5) << consistent.transpose();
  EXPECT_GT(instantaneous.head<6>().norm(), 1e-4) << instantaneous.transpose();
}

TEST(Preintegration, ResidualIsZeroAtTheTrueStatesOfANoiseFreeSimulation) {
  const ImuBias bias(Vec3(0.01, -0.02, 0.015), Vec3(0.1, 0.05, -0.08));
  for (bool irregular : {false, true}) {
    const DiscreteTruth d = discreteTruth(bias, irregular);
    for (std::size_t i : {std::size_t{0}, std::size_t{57}}) {
      for (std::size_t j : {i + 1, i + 100, d.samples.size() - 1}) {
        PreintegratedImu pim(testParams(), bias);
        for (std::size_t k = i; k < j; ++k) {
          pim.integrate(d.samples[k].omega_b, d.samples[k].acc_b,
                        nsToSeconds(d.samples[k + 1].t_ns - d.samples[k].t_ns));
        }
        const Vec9 r = pim.residual(d.states[i].pose(), d.states[i].velocity(), d.states[j].pose(),
                                    d.states[j].velocity(), bias);
        EXPECT_LT(r.norm(), 1e-10) << "i " << i << " j " << j << " irregular " << irregular;
        const NavState pred = pim.predict(d.states[i], bias);
        EXPECT_LT(d.states[j].local(pred).norm(), 1e-10);
      }
    }
  }
}

// Re-integrating from scratch with a perturbed bias_hat gives the exact derivative of the
// increments; the analytic bias Jacobians (Knowl 4) must match it.
TEST(Preintegration, BiasJacobiansMatchReintegration) {
  const ImuBias bias_hat(Vec3(0.02, -0.01, 0.03), Vec3(0.1, -0.2, 0.05));
  auto s = circleReadings(200.0, 1.5);
  testing::Random jitter(5);  // irregular intervals (2.5 to 7.5 ms)
  for (std::size_t k = 1; k + 1 < s.size(); ++k) {
    s[k].t_ns += static_cast<Timestamp>(jitter.uniform(-2.5e6, 2.5e6));
  }
  const PreintegratedImu pim = integrateAll(s, bias_hat);
  const auto deltas = [&](const Vec6& b) -> VecX {
    const PreintegratedImu p = integrateAll(s, ImuBias::fromVector(b));
    VecX out(9);
    out << logMap(pim.deltaR().transpose() * p.deltaR()), p.deltaV(), p.deltaP();
    return out;
  };
  const MatX J = testing::numericalJacobian(deltas, bias_hat.vector(), 1e-5);
  EXPECT_TRUE(testing::jacobianNear(pim.J_R_bg(), J.block(0, 0, 3, 3)));
  EXPECT_LT(J.block(0, 3, 3, 3).norm(), 1e-9);  // dR does not depend on b_a
  EXPECT_TRUE(testing::jacobianNear(pim.J_v_bg(), J.block(3, 0, 3, 3)));
  EXPECT_TRUE(testing::jacobianNear(pim.J_v_ba(), J.block(3, 3, 3, 3)));
  EXPECT_TRUE(testing::jacobianNear(pim.J_p_bg(), J.block(6, 0, 3, 3)));
  EXPECT_TRUE(testing::jacobianNear(pim.J_p_ba(), J.block(6, 3, 3, 3)));
}

// The first-order correction (Knowl 4) against integrating again: the error is second order
// in the bias change, so halving the change quarters it (paper Section VIII-A4).
TEST(Preintegration, FirstOrderBiasCorrectionErrorFallsQuadratically) {
  const auto s = circleReadings(200.0, 1.0);
  const ImuBias bias_hat;
  const PreintegratedImu pim = integrateAll(s, bias_hat);
  const Vec6 direction = (Vec6() << 1.0, -0.5, 0.7, 2.0, 1.0, -1.5).finished().normalized();
  std::vector<double> sizes, err_R, err_v, err_p;
  for (double size = 0.1; size >= 1e-3 * 0.99; size /= 2.0) {
    const ImuBias b = ImuBias::fromVector(size * direction);
    const PreintegratedDelta corrected = pim.biasCorrectedDelta(b);
    const PreintegratedImu again = integrateAll(s, b);
    sizes.push_back(size);
    err_R.push_back(logMap(again.deltaR().transpose() * corrected.R.matrix()).norm());
    err_v.push_back((again.deltaV() - corrected.v).norm());
    err_p.push_back((again.deltaP() - corrected.p).norm());
  }
  for (std::size_t i = 1; i < sizes.size(); ++i) {
    EXPECT_NEAR(err_R[i - 1] / err_R[i], 4.0, 0.25) << "|db| = " << sizes[i];
    EXPECT_NEAR(err_v[i - 1] / err_v[i], 4.0, 0.25) << "|db| = " << sizes[i];
    EXPECT_NEAR(err_p[i - 1] / err_p[i], 4.0, 0.25) << "|db| = " << sizes[i];
  }
  // And the correction beats not correcting at all by orders of magnitude at small changes.
  const ImuBias small = ImuBias::fromVector(1e-3 * direction);
  const PreintegratedImu again = integrateAll(s, small);
  EXPECT_LT(err_p.back(), 1e-3 * (again.deltaP() - pim.deltaP()).norm());
}

TEST(Preintegration, PredictWithAnotherBiasMatchesReintegrationToSecondOrder) {
  const auto s = circleReadings(200.0, 1.0);
  const sim::CircleTrajectory traj;
  const NavState x0 = traj.at(0.0).state;
  const PreintegratedImu pim = integrateAll(s, ImuBias());
  const ImuBias b(Vec3(2e-3, -1e-3, 1.5e-3), Vec3(0.02, -0.01, 0.015));
  const NavState corrected = pim.predict(x0, b);
  const NavState again = integrateAll(s, b).predict(x0, b);
  const NavState uncorrected = pim.predict(x0, ImuBias());
  // The first-order correction removes nearly all of the effect of the bias change.
  EXPECT_LT(again.local(corrected).norm(), 1e-3 * again.local(uncorrected).norm());
  EXPECT_GT(again.local(uncorrected).norm(), 1e-3);
}

TEST(Preintegration, PredictChainsAcrossIntervals) {
  // Predicting 0 -> 1 s -> 2 s equals predicting 0 -> 2 s (noise-free, same bias).
  const ImuBias bias(Vec3(0.01, 0.0, -0.01), Vec3(0.05, 0.0, 0.02));
  const auto s = circleReadings(200.0, 2.0, bias);
  const sim::CircleTrajectory traj;
  const NavState x0 = traj.at(0.0).state;
  PreintegratedImu a(testParams(), bias), b(testParams(), bias), c(testParams(), bias);
  for (std::size_t k = 0; k + 1 < s.size(); ++k) {
    const double dt = nsToSeconds(s[k + 1].t_ns - s[k].t_ns);
    (k < 200 ? a : b).integrate(s[k].omega_b, s[k].acc_b, dt);
    c.integrate(s[k].omega_b, s[k].acc_b, dt);
  }
  const NavState two_steps = b.predict(a.predict(x0, bias), bias);
  EXPECT_LT(c.predict(x0, bias).local(two_steps).norm(), 1e-10);
}

TEST(Preintegration, RefusesBadReadingsAndKeepsItsState) {
  PreintegratedImu pim(testParams());
  pim.integrate(Vec3(0.1, 0.2, 0.3), Vec3(0.0, 0.0, 9.8), 0.005);
  const Mat9 cov = pim.covariance();
  const Vec3 dv = pim.deltaV();
  const double nan = std::nan("");
  const auto expectRefused = [&](const Vec3& w, const Vec3& a, double dt, const char* field) {
    try {
      pim.integrate(w, a, dt);
      ADD_FAILURE() << "accepted a bad reading (" << field << ")";
    } catch (const InputError& e) {
      EXPECT_EQ(e.field(), field);
      EXPECT_NE(std::string(e.what()).find(field), std::string::npos) << e.what();
    }
  };
  expectRefused(Vec3::Zero(), Vec3::Zero(), 0.0, "dt");
  expectRefused(Vec3::Zero(), Vec3::Zero(), -0.005, "dt");
  expectRefused(Vec3::Zero(), Vec3::Zero(), nan, "dt");
  expectRefused(Vec3::Zero(), Vec3::Zero(), INFINITY, "dt");
  expectRefused(Vec3(nan, 0, 0), Vec3::Zero(), 0.005, "omega_b");
  expectRefused(Vec3::Zero(), Vec3(0, INFINITY, 0), 0.005, "acc_b");
  EXPECT_EQ(pim.numSamples(), 1);
  EXPECT_EQ(pim.covariance(), cov);
  EXPECT_EQ(pim.deltaV(), dv);
}

TEST(Preintegration, RefusesANonFiniteBias) {
  const ImuBias nan_bias(Vec3(std::nan(""), 0, 0), Vec3::Zero());
  EXPECT_THROW(PreintegratedImu(testParams(), nan_bias), InputError);
  PreintegratedImu pim(testParams());
  EXPECT_THROW(pim.reset(nan_bias), InputError);
}

TEST(ImuParams, ValidationSaysWhatIsWrong) {
  ImuParams p;
  std::string why;
  EXPECT_TRUE(p.validate(&why));
  p.gyro_noise_density = -1e-4;
  EXPECT_FALSE(p.validate(&why));
  EXPECT_NE(why.find("gyro_noise_density"), std::string::npos) << why;
  p = ImuParams();
  p.accel_random_walk = std::nan("");
  EXPECT_FALSE(p.validate(&why));
  EXPECT_NE(why.find("accel_random_walk"), std::string::npos) << why;
  p = ImuParams();
  p.gravity_w = Vec3(0, 0, -981);
  EXPECT_FALSE(p.validate(&why));
  EXPECT_NE(why.find("gravity"), std::string::npos) << why;
  EXPECT_THROW(PreintegratedImu{p}, InputError);
}

TEST(ImuParams, DiscreteConversions) {
  const ImuParams p = testParams();
  const Mat6 S = p.discreteMeasurementCovariance(0.005);
  EXPECT_DOUBLE_EQ(S(0, 0), 0.0007 * 0.0007 / 0.005);
  EXPECT_DOUBLE_EQ(S(5, 5), 0.019 * 0.019 / 0.005);
  EXPECT_EQ(S(0, 3), 0.0);
  const Mat6 B = p.biasRandomWalkCovariance(0.5);
  EXPECT_DOUBLE_EQ(B(1, 1), 0.5 * 0.0004 * 0.0004);
  EXPECT_DOUBLE_EQ(B(4, 4), 0.5 * 0.012 * 0.012);
}

}  // namespace
}  // namespace mvio
