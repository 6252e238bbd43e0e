// The estimator end to end on a short simulated sequence (the paper's scenario, known data
// association): accuracy against the truth, a sane NEES, determinism, and bad input.
#include <algorithm>
#include <atomic>
#include <cmath>
#include <functional>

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

// A bridged IMU gap (the reader holds the last reading across it): a keyframe interval that
// lies inside the gap still gets its IMU factor, whose covariance grows with the interval as
// the continuous-time noise does, and the estimate stays close to the truth across it.
TEST(Estimator, AKeyframeIntervalInsideAnImuGapGetsItsFactor) {
  const sim::VioScenario sc = shortScenario();
  const EstimatorParams p = paramsFor(sc);
  Estimator est(p, 0, sc.truth(0), sc.trueBias(0));
  const Timestamp gap_from = secondsToNs(1.0), gap_to = secondsToNs(1.305);
  std::size_t k = 0;
  const auto feedUntil = [&](Timestamp t) {
    for (; k < sc.imu.samples.size() && sc.imu.samples[k].t_ns <= t; ++k) {
      const Timestamp ts = sc.imu.samples[k].t_ns;
      if (ts > gap_from && ts < gap_to) continue;  // dropped: the gap
      est.addImu(sc.imu.samples[k]);
    }
  };
  // Keyframes every 0.1 s; the ones at 1.1, 1.2 and 1.3 s have no sample in their interval.
  for (int i = 1; i <= 20; ++i) {
    const Timestamp t = secondsToNs(0.1 * i);
    feedUntil(t);
    KeyframeEstimate e;
    ASSERT_NO_THROW(e = est.addKeyframe(t, {})) << "keyframe at " << 0.1 * i << " s";
    ASSERT_TRUE(e.T_w_b.translation().allFinite());
    const double err = (e.T_w_b.translation() - sc.truth(t).position()).norm();
    EXPECT_LT(err, t <= gap_from ? 0.05 : 0.5) << "keyframe at " << 0.1 * i << " s";
  }
  // Every interval has its IMU factor: 20 of them (combined factors), plus the prior.
  std::size_t imu_factors = 0;
  for (const auto& f : est.solver().factors().factors()) {
    if (f && dynamic_cast<const CombinedImuFactor*>(f.get())) ++imu_factors;
  }
  EXPECT_EQ(imu_factors, 20u);
}

// An estimator started at the scenario's true first state, its first frame observed.
struct FromTruth {
  FromTruth(const sim::VioScenario& sc, const EstimatorParams& p)
      : est(p, sc.frames.front().t_ns, sc.truth(sc.frames.front().t_ns),
            sc.trueBias(sc.frames.front().t_ns)) {
    est.observeFirst(visualObservations(sc.frames.front()));
  }
  Estimator est;
};

// Track segments: with segment_observations = K no structureless factor spans more than K
// keyframes, each observation enters at most one factor (the segments are disjoint, so
// nothing is counted twice), and the updates touch fewer variables than with one factor per
// landmark, at some cost in accuracy. Keyframes every 0.2 s, so that tracks span many.
struct SegmentRun {
  std::size_t widest = 0, observations = 0, factors = 0;
  double median_reeliminated = 0.0, position_rmse_m = 0.0, mean_nees = 0.0;
};
SegmentRun runSegmented(const sim::VioScenario& sc, int segment) {
  EstimatorParams p = paramsFor(sc);
  p.segment_observations = segment;
  std::vector<double> reeliminated;
  SegmentRun run;
  double se = 0.0;
  std::size_t n = 0;
  FromTruth run_from(sc, p);
  feedScenario(run_from.est, sc, 4, [&](const KeyframeEstimate& e) {
    reeliminated.push_back(e.update.variables_reeliminated);
    const KeyframeError err = scoreKeyframe(e, sc);
    se += err.position_m * err.position_m;
    run.mean_nees += err.nees;
    ++n;
  });
  for (const auto& f : run_from.est.solver().factors().factors()) {
    const auto* sv = dynamic_cast<const StructurelessVisionFactor*>(f.get());
    if (!sv) continue;
    run.widest = std::max(run.widest, sv->numObservations());
    run.observations += sv->numObservations();
    ++run.factors;
  }
  run.position_rmse_m = std::sqrt(se / static_cast<double>(n));
  run.mean_nees /= static_cast<double>(n);
  std::sort(reeliminated.begin(), reeliminated.end());
  run.median_reeliminated = reeliminated[reeliminated.size() / 2];
  return run;
}

TEST(Estimator, TrackSegmentsBoundTheFactorsAndCountEachObservationOnce) {
  const sim::VioScenario sc = shortScenario();
  const SegmentRun whole = runSegmented(sc, 0), segmented = runSegmented(sc, 10);
  std::cout << "one factor per landmark: widest " << whole.widest << ", " << whole.factors
            << " factors of " << whole.observations << " observations, median "
            << whole.median_reeliminated << " variables re-eliminated, RMSE "
            << whole.position_rmse_m << " m, NEES " << whole.mean_nees << "\nsegments of 10: widest "
            << segmented.widest << ", " << segmented.factors << " factors of "
            << segmented.observations << " observations, median "
            << segmented.median_reeliminated << ", RMSE " << segmented.position_rmse_m
            << " m, NEES " << segmented.mean_nees << "\n";
  ASSERT_GT(whole.widest, 20u);  // the tracks are long enough for the test to mean something
  EXPECT_LE(segmented.widest, 10u);
  EXPECT_GT(segmented.factors, whole.factors);
  // Disjoint segments: no more observations than one factor per landmark holds; only a
  // track's last single observation (a segment of one) is left out.
  EXPECT_LE(segmented.observations, whole.observations);
  EXPECT_GE(segmented.observations, 0.9 * static_cast<double>(whole.observations));
  EXPECT_LT(segmented.median_reeliminated, 0.75 * whole.median_reeliminated);
  // Measured 0.133 m against 0.068 m (0.193 / 0.153 m without the warm-up, which helps the
  // whole tracks more): the same bound as the 20 s run of TracksTheSimulatedTrajectory.
  EXPECT_LT(segmented.position_rmse_m, 0.2);
  EXPECT_GT(segmented.mean_nees, 1.0);
  EXPECT_LT(segmented.mean_nees, 20.0);
}

// The warm-up relinearises every state of the first keyframes at every step, whatever the
// thresholds, and stops once the estimator holds more keyframes than warmup_keyframes.
// Threshold relinearisation is switched off so that only the warm-up's named keys count.
std::vector<std::vector<Key>> relinearisedPerKeyframe(int warmup) {
  const sim::VioScenario sc = shortScenario();
  EstimatorParams p = paramsFor(sc);
  p.isam2.enable_relinearization = false;
  p.relinearize_newest = 0;
  p.warmup_keyframes = warmup;
  std::vector<std::vector<Key>> keys;
  runSimulatedSequence(sc, p, 10, [&](const KeyframeEstimate& e) {
    keys.resize(std::max(keys.size(), e.index + 1));
    keys[e.index] = e.update.relinearized_keys;
  });
  return keys;
}

TEST(Estimator, WarmUpRelinearisesEveryStateWhileTheGraphIsSmall) {
  const std::vector<std::vector<Key>> warm = relinearisedPerKeyframe(6);
  const std::vector<std::vector<Key>> cold = relinearisedPerKeyframe(0);
  ASSERT_EQ(warm.size(), 41u);
  ASSERT_EQ(cold.size(), 41u);
  for (std::size_t j = 2; j < 6; ++j) {
    // Keyframe j's update relinearises the states of keyframes 0 .. j-1 (those of 0 only
    // when its Delta is not zero, so from 1 on).
    for (std::size_t k = 1; k < j; ++k) {
      for (char c : {'x', 'v', 'b'}) {
        EXPECT_TRUE(std::binary_search(warm[j].begin(), warm[j].end(), symbol(c, k)))
            << "keyframe " << j << ": " << c << k << " was not relinearised";
      }
    }
  }
  for (std::size_t j = 6; j < warm.size(); ++j) {
    EXPECT_TRUE(warm[j].empty()) << "keyframe " << j << " is past the warm-up";
  }
  for (std::size_t j = 0; j < cold.size(); ++j) EXPECT_TRUE(cold[j].empty()) << j;
}

// The extra step after each update relinearises the new state too during the warm-up: its
// linearisation point moves from the IMU prediction to the first update's estimate, so what
// is left between the point and the estimate is the second Gauss-Newton step only. Without
// the warm-up (and with threshold relinearisation off) the point stays at the prediction.
std::vector<double> newestPointOffsets(int warmup, int relinearize_newest = 0,
                                       bool extra_warmup_only = true) {
  const sim::VioScenario sc = shortScenario();
  EstimatorParams p = paramsFor(sc);
  p.isam2.enable_relinearization = false;
  p.relinearize_newest = relinearize_newest;
  p.extra_updates = 1;
  p.extra_updates_warmup_only = extra_warmup_only;
  p.warmup_keyframes = warmup;
  std::vector<double> offsets;
  FromTruth run(sc, p);
  std::atomic<bool> stop{false};
  feedScenario(
      run.est, sc, 10,
      [&](const KeyframeEstimate& e) {
        const Pose3& point = run.est.solver().linearizationPoint().at<Pose3>(symbol('x', e.index));
        offsets.push_back((e.T_w_b.translation() - point.translation()).norm());
        stop = e.index == 8;
      },
      &stop);
  return offsets;
}

TEST(Estimator, WarmUpRelinearisesTheNewStateInTheExtraStep) {
  const std::vector<double> warm = newestPointOffsets(6), cold = newestPointOffsets(0);
  for (std::size_t j = 1; j <= 8; ++j) {
    std::cout << "keyframe " << j << ": estimate - linearisation point " << warm[j - 1]
              << " m with the warm-up, " << cold[j - 1] << " m without\n";
  }
  // Measured: keyframes 1-5 sum to 0.0075 m with the warm-up and 0.145 m without; 6-8 (past
  // the warm-up) to 0.083 m and 0.125 m.
  const auto sum = [](const std::vector<double>& v, std::size_t from, std::size_t to) {
    double t = 0.0;
    for (std::size_t j = from; j <= to; ++j) t += v[j - 1];
    return t;
  };
  EXPECT_LT(sum(warm, 1, 5), 0.25 * sum(cold, 1, 5));
  EXPECT_GT(sum(warm, 6, 8), 0.25 * sum(cold, 6, 8));
}

// After the warm-up a keyframe gets one step (EstimatorParams::extra_updates_warmup_only):
// with the newest state relinearised at every step, the extra step moves its linearisation
// point from the IMU prediction to the first step's estimate; without the extra step the
// point stays at the prediction, a whole Gauss-Newton step from the estimate.
TEST(Estimator, TheExtraStepEndsWithTheWarmUp) {
  const std::vector<double> only = newestPointOffsets(3, 1, true);
  const std::vector<double> always = newestPointOffsets(3, 1, false);
  ASSERT_GE(only.size(), 8u);
  ASSERT_GE(always.size(), 8u);
  for (std::size_t j = 1; j <= 8; ++j) {
    std::cout << "keyframe " << j << ": estimate - linearisation point " << only[j - 1]
              << " m with the extra step in the warm-up only, " << always[j - 1]
              << " m with it at every keyframe\n";
  }
  // The warm-up (keyframes 1-2) is the same either way.
  for (std::size_t j = 1; j <= 2; ++j) EXPECT_EQ(only[j - 1], always[j - 1]) << j;
  double a = 0.0, b = 0.0;
  for (std::size_t j = 4; j <= 8; ++j) {
    a += only[j - 1];
    b += always[j - 1];
  }
  // Measured: 0.184 m against 0.067 m over keyframes 4-8 (seeded); keyframe 3, the first
  // past the warm-up, 0.051 against 0.005 m.
  EXPECT_GT(a, 2.0 * b);
  EXPECT_GT(only[2], 5.0 * always[2]);
}

// What the warm-up is for: the first keyframes' covariance comes closer to their error.
// Without it the first seconds are overconfident, their linearisation points being the IMU predictions
// (their Delta stays under the relinearisation thresholds). 200 runs of 2 s (seeded, so the
// figures repeat to the digit): the average NEES over the keyframes at 0.5-2 s is 6.4 with
// the warm-up and 6.7 without (6 if consistent; the region for 200 runs is [5.53, 6.49]).
double earlyNees(int warmup) {
  MonteCarloParams mc;
  mc.runs = 200;
  mc.scenario.duration_s = 2.0;
  mc.estimator.warmup_keyframes = warmup;
  const MonteCarloResult r = runMonteCarlo(mc);
  EXPECT_EQ(r.nees_mean.size(), 5u);
  double sum = 0.0;
  for (std::size_t k = 1; k < r.nees_mean.size(); ++k) sum += r.nees_mean[k];
  return sum / static_cast<double>(r.nees_mean.size() - 1);
}

TEST(MonteCarlo, WarmUpReducesTheOverconfidenceOfTheFirstSeconds) {
  const double warm = earlyNees(10), cold = earlyNees(0);
  std::cout << "average NEES at 0.5-2 s over 200 runs: warm-up " << warm << ", none " << cold
            << "\n";
  EXPECT_LT(warm, cold - 0.15);
  EXPECT_GT(warm, 5.53);
  EXPECT_LT(warm, 6.49);
}

// The consistency criterion on a shorter run (50 runs of 20 s instead of 80 s, about
// 5 s on 2 cores): the average NEES over the 50 runs stays inside the two-sided region at
// the keyframe times. Measured 5.79 on average, 41 of 41 times inside (5.14-6.83); the
// covariances scaled by 0.8 or 1.2 would move the average to 7.24 or 4.83, outside.
TEST(MonteCarlo, FiftyRunsAreConsistent) {
  MonteCarloParams mc;
  mc.runs = 50;
  mc.scenario.duration_s = 20.0;
  const MonteCarloResult r = runMonteCarlo(mc);
  ASSERT_EQ(r.nees_mean.size(), 41u);
  EXPECT_NEAR(r.nees_low, 5.08, 0.01);
  EXPECT_NEAR(r.nees_high, 7.00, 0.01);
  double sum = 0.0;
  for (double n : r.nees_mean) sum += n;
  const double mean = sum / static_cast<double>(r.nees_mean.size());
  std::cout << "50 runs of 20 s: average NEES " << mean << ", " << r.fraction_inside * 100.0
            << "% of the keyframe times inside [" << r.nees_low << ", " << r.nees_high << "]\n";
  EXPECT_GT(mean, r.nees_low);
  EXPECT_LT(mean, r.nees_high);
  EXPECT_GE(r.fraction_inside, 0.95);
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

// A static start seen through the estimator alone: 20 s exactly at rest (known association;
// the static start's state and bias at the first keyframe are not known to it, only a prior
// as after a static initialisation). Without the rest factors nothing holds the state: the
// landmarks have no parallax, and the specific force a little off gravity (bias and noise)
// is taken for acceleration, so the position runs away quadratically (the 30 s fault case
// moved 45 m before the fix). With them (AtRest at every keyframe) it stays put and the
// accelerometer bias along gravity is measured.
TEST(Estimator, RestFactorsHoldAStateAtRest) {
  sim::VioScenarioParams sp;
  sp.duration_s = 20.0;
  sp.custom_trajectory = sim::staticStartTrajectory(sp.trajectory, 30.0);
  const sim::VioScenario sc = sim::makeVioScenario(sp);
  EstimatorParams p = paramsFor(sc);
  p.prior_velocity_sigma = 0.3;  // as the pipeline's static start
  p.prior_rotation_sigma = 0.02;
  const auto run = [&](bool at_rest) {
    // The first state: at rest, its bias as a static start would take it (gyro: the truth,
    // accelerometer: zero), the rotation the truth.
    const ImuBias b0(sc.trueBias(0).gyro(), Vec3::Zero());
    Estimator est(p, 0, sc.truth(0), b0);
    est.observeFirst(visualObservations(sc.frames.front()));
    std::size_t k = 0;
    KeyframeEstimate e;
    for (std::size_t f = 10; f < sc.frames.size(); f += 10) {
      const sim::CameraFrame& fr = sc.frames[f];
      while (k < sc.imu.samples.size() && sc.imu.samples[k].t_ns <= fr.t_ns) {
        est.addImu(sc.imu.samples[k++]);
      }
      e = est.addKeyframe(fr.t_ns, visualObservations(fr), std::nullopt,
                          at_rest ? std::optional<AtRest>(AtRest{}) : std::nullopt);
      // Held at rest, the landmarks' rays stay consistent (no rotation drift to mismatch them).
      if (at_rest) {
        EXPECT_EQ(e.vision_outliers, 0) << "at " << nsToSeconds(fr.t_ns) << " s";
      }
    }
    return e;
  };
  const Vec3 p_true = sc.truth(0).position();
  const KeyframeEstimate free = run(false), held = run(true);
  std::cout << "20 s at rest: without rest factors " << (free.T_w_b.translation() - p_true).norm()
            << " m off, with " << (held.T_w_b.translation() - p_true).norm() << " m\n";
  EXPECT_GT((free.T_w_b.translation() - p_true).norm(), 1.0);
  EXPECT_LT((held.T_w_b.translation() - p_true).norm(), 0.02);
  EXPECT_LT(held.v_w.norm(), 0.01);
  const Vec3 up_b = sc.truth(0).rotation().inverse() * Vec3::UnitZ();
  const ImuBias truth = sc.trueBias(held.t_ns);
  EXPECT_LT(std::abs((held.bias.acc() - truth.acc()).dot(up_b)), 0.01);
  std::cout << "accelerometer bias along gravity: " << held.bias.acc().dot(up_b) << " m/s^2, true "
            << truth.acc().dot(up_b) << "; gyro bias error " << (held.bias.gyro() - truth.gyro()).norm()
            << " rad/s\n";
}

}  // namespace
}  // namespace mvio
