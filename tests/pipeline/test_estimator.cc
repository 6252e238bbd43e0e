// The estimator end to end on a short simulated sequence (the paper's scenario, known data
// association): accuracy against the truth, a sane NEES, determinism, and bad input.
#include <gtest/gtest.h>

#include <mvio/core/error.h>
#include <mvio/experiments/monte_carlo.h>
#include <mvio/pipeline/sim_runner.h>

namespace mvio {
namespace {

EstimatorParams paramsFor(const sim::VioScenario& sc) { return estimatorParamsFor(sc); }

sim::VioScenario shortScenario(std::uint64_t seed = 1) {
  sim::VioScenarioParams sp;
  sp.duration_s = 20.0;
  sp.seed = seed;
  return sim::makeVioScenario(sp);
}

TEST(Estimator, TracksTheSimulatedTrajectory) {
  const sim::VioScenario sc = shortScenario();
  const SimRunResult r = runSimulatedSequence(sc, paramsFor(sc));
  std::cout << "20 s (" << r.distance_m << " m): online RMSE " << r.online_position_rmse_m
            << " m / " << r.online_rotation_rmse_deg << " deg, smoothed "
            << r.smoothed_position_rmse_m << " m, mean NEES " << r.mean_nees << ", back-end median "
            << r.backend_ms_median << " ms\n";
  ASSERT_EQ(r.online.size(), 41u);  // keyframes every 0.5 s
  // Measured 0.08 m online over 30 m (GTSAM's pipeline reaches about 0.12 m over 120 m on a
  // scenario like this); an estimator without working vision factors drifts by metres.
  EXPECT_LT(r.online_position_rmse_m, 0.2);
  EXPECT_LT(r.smoothed_position_rmse_m, 0.2);
  EXPECT_LT(r.online_rotation_rmse_deg, 0.5);
  // NEES of a 6-D error averages 6 if the covariance is right; a broken covariance is off by
  // orders of magnitude. (The 50-run consistency test is the experiment of issue 4.)
  EXPECT_GT(r.mean_nees, 1.0);
  EXPECT_LT(r.mean_nees, 20.0);
  // The biases are estimated, not just held: the gyro bias is closer to the truth at the end
  // than the zero-error start allows to drift.
  const ImuBias truth_end = sc.trueBias(r.smoothed.back().t_ns);
  EXPECT_LT((r.smoothed.back().bias.gyro() - truth_end.gyro()).norm(), 0.005);
  for (const auto& e : r.online) {
    ASSERT_TRUE(e.T_w_b.translation().allFinite());
    ASSERT_TRUE(e.pose_covariance.allFinite());
  }
}

// Bounded memory: with max_keyframes the graph never holds more keyframes than that, the
// estimate stays accurate and its covariance sane across the marginalisations, and every
// keyframe (marginalised or not) still has its estimate.
TEST(Estimator, BoundedMemoryKeepsTheGraphSmallAndTheEstimateSane) {
  const sim::VioScenario sc = shortScenario();
  EstimatorParams p = paramsFor(sc);
  p.max_keyframes = 10;
  std::size_t largest = 0, resets = 0, previous = 0;
  const SimRunResult r = runSimulatedSequence(sc, p, 10, [&](const KeyframeEstimate& e) {
    largest = std::max(largest, e.keyframes_in_graph);
    if (e.keyframes_in_graph < previous) ++resets;
    previous = e.keyframes_in_graph;
  });
  const SimRunResult full = runSimulatedSequence(sc, paramsFor(sc));
  std::cout << "bounded (10 keyframes): online RMSE " << r.online_position_rmse_m
            << " m, mean NEES " << r.mean_nees << "; unbounded " << full.online_position_rmse_m
            << " m\n";
  ASSERT_EQ(r.online.size(), 41u);
  ASSERT_EQ(r.smoothed.size(), 41u);
  EXPECT_LE(largest, 10u);
  EXPECT_GE(resets, 4u);  // 40 keyframes in windows of 10
  EXPECT_LT(r.online_position_rmse_m, 0.3);
  EXPECT_LT(r.online_position_rmse_m, 3.0 * full.online_position_rmse_m + 0.05);
  EXPECT_GT(r.mean_nees, 1.0);
  EXPECT_LT(r.mean_nees, 20.0);
  for (const auto& e : r.smoothed) {
    ASSERT_TRUE(e.T_w_b.translation().allFinite());
    ASSERT_TRUE(e.pose_covariance.allFinite());
  }
}

TEST(Estimator, IsDeterministic) {
  const sim::VioScenario sc = shortScenario(3);
  const SimRunResult a = runSimulatedSequence(sc, paramsFor(sc));
  const SimRunResult b = runSimulatedSequence(sc, paramsFor(sc));
  ASSERT_EQ(a.smoothed.size(), b.smoothed.size());
  for (std::size_t i = 0; i < a.smoothed.size(); ++i) {
    EXPECT_EQ(a.smoothed[i].T_w_b.translation(), b.smoothed[i].T_w_b.translation()) << i;
    EXPECT_EQ(a.smoothed[i].T_w_b.rotation().matrix(), b.smoothed[i].T_w_b.rotation().matrix())
        << i;
  }
}

TEST(Estimator, RefusesOutOfOrderInput) {
  const sim::VioScenario sc = shortScenario();
  Estimator est(paramsFor(sc), 0, sc.truth(0), sc.trueBias(0));
  est.addImu(sc.imu.samples[0]);
  est.addImu(sc.imu.samples[1]);
  EXPECT_THROW(est.addImu(sc.imu.samples[0]), InputError);
  // A keyframe with fewer than 2 IMU samples since the last one.
  EXPECT_THROW(est.addKeyframe(secondsToNs(0.004), {}), InputError);
  for (std::size_t k = 2; k <= 100; ++k) est.addImu(sc.imu.samples[k]);
  EXPECT_NO_THROW(est.addKeyframe(sc.imu.samples[100].t_ns, {}));
  EXPECT_THROW(est.addKeyframe(sc.imu.samples[50].t_ns, {}), InputError);  // backwards
}

TEST(MonteCarlo, ChiSquareQuantilesMatchTables) {
  // Tables: chi2_0.025(300) = 253.91, chi2_0.975(300) = 349.87; chi2_0.5(6) = 5.348.
  EXPECT_NEAR(chiSquareQuantile(0.025, 300), 253.91, 0.1);
  EXPECT_NEAR(chiSquareQuantile(0.975, 300), 349.87, 0.1);
  EXPECT_NEAR(chiSquareQuantile(0.5, 6), 5.348, 0.01);
  // The paper's acceptance region for 50 runs of a 6-D error: [5.0, 7.0].
  EXPECT_NEAR(chiSquareQuantile(0.025, 300) / 50, 5.08, 0.01);
  EXPECT_NEAR(chiSquareQuantile(0.975, 300) / 50, 7.00, 0.01);
}

}  // namespace
}  // namespace mvio
