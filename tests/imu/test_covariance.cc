// The propagated 9x9 covariance (Knowl 3) against the sample covariance of Monte Carlo
// re-integrations with sampled white noise: 1 s at 200 Hz with the paper's noise (Knowl 10).
#include <cmath>
#include <random>

#include <gtest/gtest.h>

#include <mvio/imu/preintegration.h>
#include <mvio/sim/imu_simulator.h>

namespace mvio {
namespace {

TEST(PreintegrationCovariance, MatchesMonteCarloOnTheCircleTrajectory) {
  sim::ImuSimOptions o;
  o.rate_hz = 200.0;
  o.duration_s = 1.0;
  o.params = ImuParams::paperSimulation();
  const auto s = sim::simulateImu(sim::CircleTrajectory(), o).samples;
  const double dt = 1.0 / o.rate_hz;

  PreintegratedImu truth(o.params);
  for (std::size_t k = 0; k + 1 < s.size(); ++k) truth.integrate(s[k].omega_b, s[k].acc_b, dt);

  // 10,000 runs: the sample covariance of each 3x3 block is then within about 2% of the
  // truth (its relative standard error is about sqrt(4 / N)), so 5% leaves no room for a
  // wrong term of the propagation while not failing by chance.
  constexpr int kRuns = 10000;
  std::mt19937_64 rng(42);
  std::normal_distribution<double> n01;
  const double sg = o.params.gyro_noise_density / std::sqrt(dt);
  const double sa = o.params.accel_noise_density / std::sqrt(dt);
  Mat9 sample = Mat9::Zero();
  for (int run = 0; run < kRuns; ++run) {
    PreintegratedImu noisy(o.params);
    for (std::size_t k = 0; k + 1 < s.size(); ++k) {
      const Vec3 nw(n01(rng), n01(rng), n01(rng)), na(n01(rng), n01(rng), n01(rng));
      noisy.integrate(s[k].omega_b + sg * nw, s[k].acc_b + sa * na, dt);
    }
    // The generative model of Knowl 2: dR~ = dR Exp(dphi), dv~ = dv + delta_v, ...
    Vec9 e;
    e << logMap(truth.deltaR().transpose() * noisy.deltaR()), noisy.deltaV() - truth.deltaV(),
        noisy.deltaP() - truth.deltaP();
    sample += e * e.transpose();
  }
  sample /= kRuns;
  const Mat9& predicted = truth.covariance();

  const double rel = (sample - predicted).norm() / predicted.norm();
  std::cout << "relative Frobenius error of the propagated covariance: " << rel << '\n';
  EXPECT_LT(rel, 0.05);
  // The whole matrix is dominated by the velocity and position blocks; check each block on
  // its own scale too, so that an error in the rotation part cannot hide.
  for (int bi = 0; bi < 3; ++bi) {
    for (int bj = 0; bj <= bi; ++bj) {
      const Mat3 S = sample.block<3, 3>(3 * bi, 3 * bj);
      const Mat3 P = predicted.block<3, 3>(3 * bi, 3 * bj);
      const double scale = std::sqrt(predicted.block<3, 3>(3 * bi, 3 * bi).norm() *
                                     predicted.block<3, 3>(3 * bj, 3 * bj).norm());
      EXPECT_LT((S - P).norm() / scale, 0.05) << "block (" << bi << ", " << bj << ")";
    }
  }
  // The cross-covariances are not negligible here: the test would catch a propagation that
  // dropped them.
  const double rv_scale =
      std::sqrt(predicted.block<3, 3>(0, 0).norm() * predicted.block<3, 3>(3, 3).norm());
  const double rv_norm = predicted.block<3, 3>(3, 0).norm();
  EXPECT_GT(rv_norm, 0.05 * rv_scale);
}

}  // namespace
}  // namespace mvio
