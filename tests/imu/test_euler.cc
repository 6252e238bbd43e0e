// Euler-angle preintegration (appendix E, Knowl 8): the baseline. Its helpers against
// numerical derivatives, agreement with the on-manifold version as dt -> 0, its covariance
// against Monte Carlo away from gimbal lock, and its failure near pitch = 90 degrees where
// the on-manifold covariance stays consistent.
#include <cmath>
#include <random>

#include <gtest/gtest.h>

#include <mvio/experiments/euler_comparison.h>
#include <mvio/imu/euler_preintegration.h>
#include <mvio/imu/preintegration.h>

#include "testing/numerical.h"

namespace mvio {
namespace {

ImuParams paperNoise() { return ImuParams::paperSimulation(); }

TEST(EulerAngles, RoundTripAndRateMatrix) {
  testing::Random rng(1);
  for (int i = 0; i < 100; ++i) {
    const Vec3 th(rng.uniform(-3, 3), rng.uniform(-1.5, 1.5), rng.uniform(-3, 3));
    EXPECT_LT((rotationToEulerZyx(eulerZyxToRotation(th)) - th).norm(), 1e-9);
    const Vec3 w = rng.normal3();
    Mat3 J;
    eulerRateMatrixInverse(th, w, &J);
    const auto f = [&](const Vec3& t) -> VecX { return eulerRateMatrixInverse(t) * w; };
    EXPECT_TRUE(testing::jacobianNear(J, testing::numericalJacobian(f, th)));
    // E'^-1 maps omega_b to Euler rates: R(theta + rates dt) ~= R(theta) Exp(omega dt).
    const double dt = 1e-6;
    const Vec3 rates = eulerRateMatrixInverse(th) * w;
    const Mat3 R1 = eulerZyxToRotation(th + rates * dt);
    EXPECT_LT((logMap(eulerZyxToRotation(th).transpose() * R1) - w * dt).norm(), 1e-10);
  }
}

TEST(EulerPreintegration, AgreesWithOnManifoldAtFirstOrderInDt) {
  const Vec3 w(0.4, -0.3, 0.8), a(0.5, 0.2, 9.7);
  std::vector<double> err;
  for (double dt : {0.01, 0.005, 0.0025}) {
    EulerPreintegratedImu e(paperNoise());
    PreintegratedImu m(paperNoise());
    for (int k = 0; k < std::lround(1.0 / dt); ++k) {
      e.integrate(w, a, dt);
      m.integrate(w, a, dt);
    }
    // The on-manifold rotation is exact here (constant rate); Euler's error is O(dt).
    err.push_back(logMap(m.deltaR().transpose() * e.deltaR()).norm());
  }
  EXPECT_NEAR(err[0] / err[1], 2.0, 0.2);
  EXPECT_NEAR(err[1] / err[2], 2.0, 0.2);
  EXPECT_GT(err[0], 1e-5);
}

// Monte Carlo in each method's own coordinates, with constant true readings.
PreintegrationMonteCarlo monteCarlo(const Vec3& w, const Vec3& a, double duration, int runs) {
  std::mt19937_64 rng(9);
  return preintegrationMonteCarlo(paperNoise(), w, a, duration, 0.005, runs, rng);
}

TEST(EulerPreintegration, CovarianceMatchesMonteCarloAwayFromGimbalLock) {
  const PreintegrationMonteCarlo mc = monteCarlo(Vec3(0.3, 0.2, -0.4), Vec3(0.3, -0.2, 9.81), 1.0, 4000);
  const Mat3 Pr = mc.euler_predicted.topLeftCorner<3, 3>(),
             Sr = mc.euler_sample.topLeftCorner<3, 3>();
  EXPECT_LT((Sr - Pr).norm() / Pr.norm(), 0.08);
  EXPECT_LT((mc.euler_sample - mc.euler_predicted).norm() / mc.euler_predicted.norm(), 0.08);
  EXPECT_LT(klDivergence(mc.euler_sample, mc.euler_predicted), 0.05);
}

TEST(EulerPreintegration, CovarianceBreaksDownThroughGimbalLockWhereSo3DoesNot) {
  // A pure pitch rate: the relative pitch reaches 89 degrees (still fine for Euler angles:
  // with this little noise the linearisation holds) or passes through 90 degrees after
  // 0.994 s, where E'^-1 is singular: the Euler covariance no longer describes the errors,
  // while the on-manifold covariance does not depend on the attitude at all.
  // (Measured: KL 0.016 for both at 89 deg; at 90.5 deg SO(3) 0.016, Euler about 130.)
  const Vec3 a(0.0, 0.0, 9.81);
  const PreintegrationMonteCarlo fine = monteCarlo(Vec3(0.0, 89.0 * M_PI / 180.0, 0.0), a, 1.0, 2000);
  EXPECT_LT(klDivergence(fine.euler_sample, fine.euler_predicted), 0.05);
  EXPECT_LT(klDivergence(fine.so3_sample, fine.so3_predicted), 0.05);
  const PreintegrationMonteCarlo through = monteCarlo(Vec3(0.0, 90.5 * M_PI / 180.0, 0.0), a, 1.0, 2000);
  const double kl_so3 = klDivergence(through.so3_sample, through.so3_predicted);
  const double kl_euler = klDivergence(through.euler_sample, through.euler_predicted);
  std::cout << "KL through gimbal lock: SO(3) " << kl_so3 << ", Euler " << kl_euler << '\n';
  EXPECT_LT(kl_so3, 0.05);
  EXPECT_TRUE(!std::isfinite(kl_euler) || kl_euler > 10.0) << kl_euler;
}

}  // namespace
}  // namespace mvio
