// The propagated 9x9 covariance (Knowl 3) against the sample covariance of Monte Carlo
// re-integrations with sampled white noise: 1 s at 200 Hz with the paper's noise (Knowl 10).
#include <cmath>
#include <random>

#include <gtest/gtest.h>

#include <mvio/core/random.h>
#include <mvio/imu/preintegration.h>
#include <mvio/sim/imu_simulator.h>

namespace mvio {
namespace {

// Each 3x3 block of `sample` against `predicted`, on the block's own scale (so that an error
// in a small block cannot hide behind the large ones).
template <int N>
void expectBlocksNear(const Eigen::Matrix<double, N, N>& sample,
                      const Eigen::Matrix<double, N, N>& predicted, double tolerance) {
  for (int bi = 0; bi < N / 3; ++bi) {
    for (int bj = 0; bj <= bi; ++bj) {
      const Mat3 S = sample.template block<3, 3>(3 * bi, 3 * bj);
      const Mat3 P = predicted.template block<3, 3>(3 * bi, 3 * bj);
      const double scale = std::sqrt(predicted.template block<3, 3>(3 * bi, 3 * bi).norm() *
                                     predicted.template block<3, 3>(3 * bj, 3 * bj).norm());
      EXPECT_LT((S - P).norm() / scale, tolerance) << "block (" << bi << ", " << bj << ")";
    }
  }
}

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
      const Vec3 nw = normal3ZYX(rng, n01), na = normal3ZYX(rng, n01);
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
  expectBlocksNear(sample, predicted, 0.05);
  // The cross-covariances are not negligible here: the test would catch a propagation that
  // dropped them.
  const double rv_scale =
      std::sqrt(predicted.block<3, 3>(0, 0).norm() * predicted.block<3, 3>(3, 3).norm());
  const double rv_norm = predicted.block<3, 3>(3, 0).norm();
  EXPECT_GT(rv_norm, 0.05 * rv_scale);
}


// With ImuCovariance::kWithBiasRandomWalk: the joint covariance of the combined residual
// [r_dR, r_dv, r_dp, b_j - b_i] when the bias walks from b_i during the interval, against
// Monte Carlo. The random walks are 25x the paper's so that the walk dominates the 9x9 block
// and its cross-covariance with the bias change is large: a propagation that dropped either
// fails by far more than the 5% tolerance.
TEST(PreintegrationCovariance, CombinedCovarianceWithAWalkingBiasMatchesMonteCarlo) {
  sim::ImuSimOptions o;
  o.rate_hz = 200.0;
  o.duration_s = 1.0;
  o.params = ImuParams::paperSimulation();
  o.params.gyro_random_walk *= 25.0;
  o.params.accel_random_walk *= 25.0;
  const auto s = sim::simulateImu(sim::CircleTrajectory(), o).samples;
  const double dt = 1.0 / o.rate_hz;

  PreintegratedImu truth(o.params, ImuBias(), ImuCovariance::kWithBiasRandomWalk);
  for (std::size_t k = 0; k + 1 < s.size(); ++k) truth.integrate(s[k].omega_b, s[k].acc_b, dt);

  constexpr int kRuns = 10000;
  std::mt19937_64 rng(7);
  std::normal_distribution<double> n01;
  const auto randn3 = [&] { return normal3ZYX(rng, n01); };
  const double sg = o.params.gyro_noise_density / std::sqrt(dt);
  const double sa = o.params.accel_noise_density / std::sqrt(dt);
  const double sbg = std::sqrt(o.params.gyroBiasStepVariance(dt));
  const double sba = std::sqrt(o.params.accelBiasStepVariance(dt));
  Mat15 sample = Mat15::Zero();
  for (int run = 0; run < kRuns; ++run) {
    PreintegratedImu noisy(o.params);  // integrated at b_hat = b_i = 0
    Vec3 bg = Vec3::Zero(), ba = Vec3::Zero();
    for (std::size_t k = 0; k + 1 < s.size(); ++k) {
      noisy.integrate(s[k].omega_b + bg + sg * randn3(), s[k].acc_b + ba + sa * randn3(), dt);
      bg += sbg * randn3();
      ba += sba * randn3();
    }
    // The residual at the true states is the noise-free increments minus the measured ones.
    Vec15 r;
    r << logMap(noisy.deltaR().transpose() * truth.deltaR()), truth.deltaV() - noisy.deltaV(),
        truth.deltaP() - noisy.deltaP(), bg, ba;
    sample += r * r.transpose();
  }
  sample /= kRuns;
  const Mat15 predicted = truth.combinedCovariance();

  // Each 3x3 block on its own scale (blocks: rotation, velocity, position, b_g, b_a).
  expectBlocksNear(sample, predicted, 0.05);
  // What the test guards: the walk's share of the 9x9 block and the cross-covariance with
  // the bias change are both large here.
  const Mat9 noise_only = truth.covariance();
  const double rr = predicted.topLeftCorner<3, 3>().norm();
  const double rr_noise = noise_only.topLeftCorner<3, 3>().norm();
  EXPECT_GT(rr, 3.0 * rr_noise);
  const double rg_scale =
      std::sqrt(predicted.block<3, 3>(0, 0).norm() * predicted.block<3, 3>(9, 9).norm());
  const double rg = predicted.block<3, 3>(0, 9).norm();
  EXPECT_GT(rg, 0.3 * rg_scale);
  // With the walk switched off (zero densities are not valid, so tiny ones) the combined
  // covariance reduces to the measurement-noise covariance.
  ImuParams still = o.params;
  still.gyro_random_walk = still.accel_random_walk = 1e-12;
  PreintegratedImu a(still, ImuBias(), ImuCovariance::kWithBiasRandomWalk), b(still);
  for (std::size_t k = 0; k + 1 < s.size(); ++k) {
    a.integrate(s[k].omega_b, s[k].acc_b, dt);
    b.integrate(s[k].omega_b, s[k].acc_b, dt);
  }
  const Mat9 top = a.combinedCovariance().topLeftCorner<9, 9>();
  EXPECT_LT((top - b.covariance()).norm(), 1e-12 * b.covariance().norm());
  EXPECT_LT((b.covariance() - a.covariance()).norm(), 1e-15 * b.covariance().norm());
}

}  // namespace
}  // namespace mvio
