// The preintegrated IMU factor, the bias random-walk factor and the priors: every analytic
// Jacobian against central differences through the solver's retraction at 100+ random
// states (rotations up to ~3 rad, nonzero bias updates), whitening, and zero error at truth.
#include <gtest/gtest.h>

#include <mvio/core/error.h>
#include <mvio/factors/imu_factor.h>
#include <mvio/sim/imu_simulator.h>

#include "testing/numerical.h"

namespace mvio {
namespace {

using testing::jacobianNear;
using testing::numericalJacobian;

ImuParams paperNoise() { return ImuParams::paperSimulation(); }

// A preintegration over `duration` of random but smooth-ish readings at 200 Hz.
PreintegratedImu randomPreintegration(testing::Random& rng, double duration) {
  const ImuBias bias_hat(rng.normal3(0.01), rng.normal3(0.1));
  PreintegratedImu pim(paperNoise(), bias_hat);
  const Vec3 w0 = rng.normal3(1.0), a0 = rng.normal3(2.0) + Vec3(0, 0, 9.81);
  const int n = static_cast<int>(duration * 200);
  for (int k = 0; k < n; ++k) {
    pim.integrate(w0 + rng.normal3(0.2), a0 + rng.normal3(0.5), 0.005);
  }
  return pim;
}

struct ImuCase {
  PreintegratedImu pim;
  Pose3 Ti, Tj;
  Vec3 vi, vj;
  ImuBias bi;
};

// States near (but not at) the prediction, with large absolute rotations and a bias that
// differs from the linearisation point (so the bias-correction terms are exercised).
ImuCase randomCase(testing::Random& rng) {
  PreintegratedImu pim = randomPreintegration(rng, rng.uniform(0.05, 1.0));
  const Pose3 Ti(rng.rotation(2.5, 3.1), rng.normal3(10.0));
  const Vec3 vi = rng.normal3(3.0);
  const ImuBias bi =
      ImuBias(pim.biasHat().gyro() + rng.normal3(0.02), pim.biasHat().acc() + rng.normal3(0.2));
  const NavState pred = pim.predict(NavState(Ti, vi), bi);
  Vec9 d;
  d << rng.normal3(0.2), rng.normal3(0.3), rng.normal3(0.3);
  const NavState xj = pred.retract(d);
  return {pim, Ti, xj.pose(), vi, xj.velocity(), bi};
}

TEST(ImuFactor, JacobiansMatchCentralDifferencesAtRandomStates) {
  testing::Random rng(2024);
  for (int trial = 0; trial < 150; ++trial) {
    const ImuCase c = randomCase(rng);
    const PreintegratedImu& p = c.pim;
    Mat96 J_Ti, J_Tj, J_bi;
    Mat93 J_vi, J_vj;
    p.residual(c.Ti, c.vi, c.Tj, c.vj, c.bi, &J_Ti, &J_vi, &J_Tj, &J_vj, &J_bi);
    const auto r = [&](const Pose3& Ti, const Vec3& vi, const Pose3& Tj, const Vec3& vj,
                       const ImuBias& bi) -> VecX { return p.residual(Ti, vi, Tj, vj, bi); };
    EXPECT_TRUE(jacobianNear(
        J_Ti,
        numericalJacobian([&](const Pose3& x) { return r(x, c.vi, c.Tj, c.vj, c.bi); }, c.Ti)))
        << "T_i, trial " << trial;
    EXPECT_TRUE(jacobianNear(
        J_vi, numericalJacobian([&](const Vec3& x) { return r(c.Ti, x, c.Tj, c.vj, c.bi); }, c.vi)))
        << "v_i, trial " << trial;
    EXPECT_TRUE(jacobianNear(
        J_Tj,
        numericalJacobian([&](const Pose3& x) { return r(c.Ti, c.vi, x, c.vj, c.bi); }, c.Tj)))
        << "T_j, trial " << trial;
    EXPECT_TRUE(jacobianNear(
        J_vj, numericalJacobian([&](const Vec3& x) { return r(c.Ti, c.vi, c.Tj, x, c.bi); }, c.vj)))
        << "v_j, trial " << trial;
    EXPECT_TRUE(jacobianNear(
        J_bi,
        numericalJacobian([&](const ImuBias& x) { return r(c.Ti, c.vi, c.Tj, c.vj, x); }, c.bi)))
        << "b_i, trial " << trial;
  }
}

TEST(ImuFactor, JacobiansHoldAtTheLinearisationBiasAndAtZeroResidual) {
  testing::Random rng(7);
  for (int trial = 0; trial < 20; ++trial) {
    const PreintegratedImu pim = randomPreintegration(rng, 0.5);
    const NavState xi(rng.rotation(0.0, 3.1), rng.normal3(5.0), rng.normal3(2.0));
    const NavState xj = pim.predict(xi, pim.biasHat());
    Mat96 J_Ti, J_Tj, J_bi;
    Mat93 J_vi, J_vj;
    const Vec9 r0 = pim.residual(xi.pose(), xi.velocity(), xj.pose(), xj.velocity(), pim.biasHat(),
                                 &J_Ti, &J_vi, &J_Tj, &J_vj, &J_bi);
    EXPECT_LT(r0.norm(), 1e-10);
    const auto f = [&](const ImuBias& b) -> VecX {
      return pim.residual(xi.pose(), xi.velocity(), xj.pose(), xj.velocity(), b);
    };
    EXPECT_TRUE(jacobianNear(J_bi, numericalJacobian(f, pim.biasHat())));
    const auto g = [&](const Pose3& T) -> VecX {
      return pim.residual(T, xi.velocity(), xj.pose(), xj.velocity(), pim.biasHat());
    };
    EXPECT_TRUE(jacobianNear(J_Ti, numericalJacobian(g, xi.pose())));
  }
}

TEST(ImuFactor, LinearizeWhitensByThePreintegratedCovariance) {
  testing::Random rng(3);
  const ImuCase c = randomCase(rng);
  const ImuFactor f(symbol('x', 0), symbol('v', 0), symbol('x', 1), symbol('v', 1), symbol('b', 0),
                    c.pim);
  Values x;
  x.insert(symbol('x', 0), c.Ti);
  x.insert(symbol('v', 0), c.vi);
  x.insert(symbol('x', 1), c.Tj);
  x.insert(symbol('v', 1), c.vj);
  x.insert(symbol('b', 0), c.bi);

  std::vector<MatX> J;
  const VecX rw = f.linearize(x, &J);
  const Vec9 r = c.pim.residual(c.Ti, c.vi, c.Tj, c.vj, c.bi);
  const Mat9 info = c.pim.covariance().inverse();
  EXPECT_NEAR(rw.squaredNorm(), r.dot(info * r), 1e-8 * r.dot(info * r));
  EXPECT_NEAR(f.error(x), 0.5 * r.dot(info * r), 1e-8 * r.dot(info * r));
  ASSERT_EQ(J.size(), 5u);
  EXPECT_EQ(J[0].cols(), 6);
  EXPECT_EQ(J[1].cols(), 3);
  EXPECT_EQ(J[4].cols(), 6);
  // The whitened Jacobian of the bias block equals W times the analytic one.
  Mat96 J_bi;
  c.pim.residual(c.Ti, c.vi, c.Tj, c.vj, c.bi, nullptr, nullptr, nullptr, nullptr, &J_bi);
  const MatX& W = f.noiseModel().sqrtInformation();
  EXPECT_LT((J[4] - W * J_bi).norm(), 1e-9 * (W * J_bi).norm());
  // W^T W is the information matrix.
  EXPECT_LT((W.transpose() * W - info).norm(), 1e-8 * info.norm());
}

TEST(ImuFactor, ZeroErrorAtTheTrueStatesOfAStaticGravityCancellingCase) {
  // A body at rest with a yaw rate: the reading cancels gravity, and the truth is known.
  const ImuParams p = paperNoise();
  PreintegratedImu pim(p);
  for (int k = 0; k < 1000; ++k) pim.integrate(Vec3(0, 0, M_PI / 10), Vec3(0, 0, 9.81), 0.001);
  const Pose3 Ti(SO3(), Vec3(1, 2, 3));
  const Pose3 Tj(SO3::exp(Vec3(0, 0, M_PI / 10)), Vec3(1, 2, 3));
  const Vec9 r = pim.residual(Ti, Vec3::Zero(), Tj, Vec3::Zero(), ImuBias());
  EXPECT_LT(r.norm(), 1e-12);
}

TEST(ImuFactor, RefusesAnIntervalOfOneSampleWithAClearError) {
  PreintegratedImu pim(paperNoise());
  pim.integrate(Vec3(0.1, 0.2, 0.3), Vec3(0.0, 0.0, 9.81), 0.005);
  try {
    ImuFactor f(symbol('x', 0), symbol('v', 0), symbol('x', 1), symbol('v', 1), symbol('b', 0),
                pim);
    FAIL() << "accepted a singular covariance";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("at least 2 IMU samples"), std::string::npos);
  }
  pim.integrate(Vec3(0.1, 0.2, 0.3), Vec3(0.0, 0.0, 9.81), 0.005);
  EXPECT_NO_THROW(ImuFactor(symbol('x', 0), symbol('v', 0), symbol('x', 1), symbol('v', 1),
                            symbol('b', 0), pim));
}

TEST(CombinedImuFactor, JacobiansMatchCentralDifferencesAndTheResidualStacksBothFactors) {
  testing::Random rng(99);
  for (int trial = 0; trial < 60; ++trial) {
    const ImuCase c0 = randomCase(rng);
    // The same readings, preintegrated with the bias walk in the covariance.
    PreintegratedImu pim(paperNoise(), c0.pim.biasHat(), ImuCovariance::kWithBiasRandomWalk);
    testing::Random rng2(1000 + trial);
    const Vec3 w0 = rng2.normal3(1.0), a0 = rng2.normal3(2.0) + Vec3(0, 0, 9.81);
    for (int k = 0; k < 60; ++k) pim.integrate(w0 + rng2.normal3(0.2), a0 + rng2.normal3(0.5), 0.005);
    const ImuBias bj(c0.bi.gyro() + rng.normal3(0.01), c0.bi.acc() + rng.normal3(0.1));
    const CombinedImuFactor f(symbol('x', 0), symbol('v', 0), symbol('x', 1), symbol('v', 1),
                              symbol('b', 0), symbol('b', 1), pim);
    MatRC<15, 6> J_Ti, J_Tj, J_bi, J_bj;
    MatRC<15, 3> J_vi, J_vj;
    const Vec15 r0 = f.evaluate(c0.Ti, c0.vi, c0.Tj, c0.vj, c0.bi, bj, &J_Ti, &J_vi, &J_Tj, &J_vj,
                                &J_bi, &J_bj);
    EXPECT_TRUE(r0.head<9>().isApprox(pim.residual(c0.Ti, c0.vi, c0.Tj, c0.vj, c0.bi)));
    EXPECT_TRUE(r0.tail<6>().isApprox(bj.vector() - c0.bi.vector()));
    const auto r = [&](const Pose3& Ti, const Vec3& vi, const Pose3& Tj, const Vec3& vj,
                       const ImuBias& b0, const ImuBias& b1) -> VecX {
      return f.evaluate(Ti, vi, Tj, vj, b0, b1, nullptr, nullptr, nullptr, nullptr, nullptr,
                        nullptr);
    };
    const auto& c = c0;
    EXPECT_TRUE(jacobianNear(J_Ti, numericalJacobian(
                                       [&](const Pose3& x) { return r(x, c.vi, c.Tj, c.vj, c.bi, bj); },
                                       c.Ti)));
    EXPECT_TRUE(jacobianNear(J_vi, numericalJacobian(
                                       [&](const Vec3& x) { return r(c.Ti, x, c.Tj, c.vj, c.bi, bj); },
                                       c.vi)));
    EXPECT_TRUE(jacobianNear(J_Tj, numericalJacobian(
                                       [&](const Pose3& x) { return r(c.Ti, c.vi, x, c.vj, c.bi, bj); },
                                       c.Tj)));
    EXPECT_TRUE(jacobianNear(J_vj, numericalJacobian(
                                       [&](const Vec3& x) { return r(c.Ti, c.vi, c.Tj, x, c.bi, bj); },
                                       c.vj)));
    EXPECT_TRUE(jacobianNear(J_bi, numericalJacobian(
                                       [&](const ImuBias& x) { return r(c.Ti, c.vi, c.Tj, c.vj, x, bj); },
                                       c.bi)))
        << "b_i, trial " << trial;
    EXPECT_TRUE(jacobianNear(J_bj, numericalJacobian(
                                       [&](const ImuBias& x) { return r(c.Ti, c.vi, c.Tj, c.vj, c.bi, x); },
                                       bj)));
  }
}

TEST(CombinedImuFactor, RefusesAPreintegrationWithoutTheBiasWalk) {
  PreintegratedImu pim(paperNoise());
  for (int k = 0; k < 10; ++k) pim.integrate(Vec3(0.1, 0, 0), Vec3(0, 0, 9.81), 0.005);
  try {
    CombinedImuFactor f(symbol('x', 0), symbol('v', 0), symbol('x', 1), symbol('v', 1),
                        symbol('b', 0), symbol('b', 1), pim);
    FAIL() << "expected an InputError";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("kWithBiasRandomWalk"), std::string::npos) << e.what();
  }
}

TEST(BiasRandomWalkFactor, ResidualJacobiansAndCovariance) {
  const ImuParams p = paperNoise();
  const BiasRandomWalkFactor f(symbol('b', 0), symbol('b', 1), 0.5, p);
  const ImuBias b0(Vec3(0.01, 0.02, 0.03), Vec3(0.1, 0.2, 0.3));
  const ImuBias b1(Vec3(0.02, 0.0, 0.03), Vec3(0.0, 0.2, 0.5));
  Mat6 J0, J1;
  const Vec6 r = f.evaluate(b0, b1, &J0, &J1);
  EXPECT_LT((r - (b1.vector() - b0.vector())).norm(), 1e-15);
  EXPECT_TRUE(jacobianNear(
      J0, numericalJacobian(
              [&](const ImuBias& b) -> VecX { return f.evaluate(b, b1, nullptr, nullptr); }, b0)));
  EXPECT_TRUE(jacobianNear(
      J1, numericalJacobian(
              [&](const ImuBias& b) -> VecX { return f.evaluate(b0, b, nullptr, nullptr); }, b1)));
  EXPECT_LT((f.noiseModel().covariance() - p.biasRandomWalkCovariance(0.5)).norm(), 1e-18);
}

TEST(PriorFactor, PoseAndVectorPriorsHaveNumericalJacobians) {
  testing::Random rng(5);
  for (int i = 0; i < 100; ++i) {
    const Pose3 prior(rng.rotation(0, 3.1), rng.normal3(3.0));
    const Pose3 x = prior.retract((Vec6() << rng.normal3(0.5), rng.normal3(1.0)).finished());
    const PriorFactor<Pose3> f(symbol('x', 0), prior, NoiseModel::isotropic(6, 0.1));
    Mat6 J;
    f.evaluate(x, &J);
    EXPECT_TRUE(jacobianNear(
        J, numericalJacobian([&](const Pose3& y) -> VecX { return f.evaluate(y, nullptr); }, x)));
  }
  const PriorFactor<Vec3> fv(symbol('v', 0), Vec3(1, 2, 3), NoiseModel::isotropic(3, 0.1));
  Mat3 Jv;
  EXPECT_LT((fv.evaluate(Vec3(2, 2, 3), &Jv) - Vec3(1, 0, 0)).norm(), 1e-15);
  EXPECT_EQ(Jv, Mat3::Identity());
}

TEST(PoseBetweenFactor, ZeroAtTheMeasurementAndNumericalJacobians) {
  testing::Random rng(8);
  for (int i = 0; i < 100; ++i) {
    const Pose3 Ti(rng.rotation(0, 3.1), rng.normal3(5.0));
    const Pose3 Z(rng.rotation(0, 3.1), rng.normal3(2.0));
    const PoseBetweenFactor f(symbol('x', 0), symbol('x', 1), Z, NoiseModel::isotropic(6, 0.1));
    EXPECT_LT(f.evaluate(Ti, Ti * Z, nullptr, nullptr).norm(), 1e-12);
    const Pose3 Tj = (Ti * Z).retract((Vec6() << rng.normal3(0.3), rng.normal3(0.5)).finished());
    Mat6 Ji, Jj;
    f.evaluate(Ti, Tj, &Ji, &Jj);
    EXPECT_TRUE(jacobianNear(
        Ji, numericalJacobian(
                [&](const Pose3& x) -> VecX { return f.evaluate(x, Tj, nullptr, nullptr); }, Ti)));
    EXPECT_TRUE(jacobianNear(
        Jj, numericalJacobian(
                [&](const Pose3& x) -> VecX { return f.evaluate(Ti, x, nullptr, nullptr); }, Tj)));
  }
}

TEST(StatePriorFactor, FullStateResidualAndJacobians) {
  testing::Random rng(6);
  Mat15 L = Mat15::Random();
  const Mat15 cov = L * L.transpose() + 0.1 * Mat15::Identity();  // correlated blocks
  const Pose3 T0(rng.rotation(), rng.normal3());
  const Vec3 v0 = rng.normal3();
  const ImuBias b0(rng.normal3(0.01), rng.normal3(0.1));
  const StatePriorFactor f(symbol('x', 0), symbol('v', 0), symbol('b', 0), T0, v0, b0, cov);
  for (int i = 0; i < 100; ++i) {
    const Pose3 T = T0.retract((Vec6() << rng.normal3(0.5), rng.normal3(1.0)).finished());
    const Vec3 v = v0 + rng.normal3();
    const ImuBias b(rng.normal3(0.01), rng.normal3(0.1));
    MatRC<15, 6> JT, Jb;
    MatRC<15, 3> Jv;
    f.evaluate(T, v, b, &JT, &Jv, &Jb);
    const auto r = [&](const Pose3& TT, const Vec3& vv, const ImuBias& bb) -> VecX {
      return f.evaluate(TT, vv, bb, nullptr, nullptr, nullptr);
    };
    EXPECT_TRUE(jacobianNear(JT, numericalJacobian([&](const Pose3& y) { return r(y, v, b); }, T)));
    EXPECT_TRUE(jacobianNear(Jv, numericalJacobian([&](const Vec3& y) { return r(T, y, b); }, v)));
    EXPECT_TRUE(
        jacobianNear(Jb, numericalJacobian([&](const ImuBias& y) { return r(T, v, y); }, b)));
  }
  EXPECT_LT((f.noiseModel().covariance() - cov).norm(), 1e-9 * cov.norm());
}

}  // namespace
}  // namespace mvio
