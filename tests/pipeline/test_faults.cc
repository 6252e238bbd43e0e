// Fault injection on a short rendered sequence (issue 7): the standard cases of
// `mvio experiment faults`, composed so that three runs cover a stream hole, refused inputs
// (repeated, out-of-order and NaN), broken images and a sensor spike; shorter variants of
// the static start and of pure rotation. The full list runs as
// the experiment (docs/robustness.md).
#include <iostream>

#include <gtest/gtest.h>

#include <mvio/experiments/faults.h>

namespace mvio {
namespace {

constexpr double kDuration = 10.0;

FaultCase standardCase(const std::string& name) {
  for (const FaultCase& c : standardFaultCases(kDuration)) {
    if (c.name == name) return c;
  }
  ADD_FAILURE() << "no case " << name;
  return {};
}

/// The cases applied one after the other, with the strictest of their requirements.
FaultCase composed(const std::vector<std::string>& names) {
  FaultCase all;
  std::vector<FaultCase> parts;
  for (const auto& n : names) parts.push_back(standardCase(n));
  all.name = "composed";
  all.max_ate_m = 1e9;
  all.max_reinitializations = 0;
  for (const auto& p : parts) {
    all.max_ate_m = std::min(all.max_ate_m, p.max_ate_m);
    all.min_refused += p.min_refused;
    all.max_reinitializations = std::max(all.max_reinitializations, p.max_reinitializations);
  }
  all.apply = [parts](SensorStreams& s) {
    for (const auto& p : parts) p.apply(s);
  };
  return all;
}

void printRest(const FaultOutcome& r) {
  std::cout << r.name << ": " << r.initialization << "\nATE " << (r.ate_m ? *r.ate_m : -1.0)
            << " m; at rest: " << r.rest_frames << " frames, " << r.rest_keyframes
            << " keyframes, moved " << r.rest_drift_m << " m (smoothed keyframes "
            << r.rest_drift_smoothed_m << " m), speed at most " << r.rest_max_speed << " m/s\n";
}

void expectAsRequired(const FaultOutcome& r) {
  EXPECT_FALSE(r.crashed) << r.crash_message;
  EXPECT_EQ(r.non_finite_outputs, 0);
  EXPECT_GT(r.frames_estimated, r.frames / 2) << r.name;
  EXPECT_TRUE(r.passed) << r.name << ": " << r.verdict;
}

TEST(Faults, AHalfSecondImuGapIsSurvived) {
  const FaultCase c = standardCase("imu_gap_0.5s");
  const FaultOutcome r = runFaultCase(defaultFaultRunParams(kDuration), c);
  expectAsRequired(r);
  // The verdict is not vacuous: the same outcome fails a requirement it does not meet.
  FaultCase demanding = c;
  demanding.min_refused = 1;
  demanding.max_ate_m = 1e-6;
  FaultOutcome judged = r;
  judgeFaultOutcome(demanding, &judged);
  EXPECT_FALSE(judged.passed);
  EXPECT_NE(judged.verdict.find("inputs refused"), std::string::npos) << judged.verdict;
  EXPECT_NE(judged.verdict.find("ATE"), std::string::npos) << judged.verdict;
}

TEST(Faults, RepeatedOutOfOrderAndNanInputsAreRefusedCountedAndSkipped) {
  const FaultCase c = composed({"imu_duplicate_timestamps", "imu_out_of_order",
                                "frames_out_of_order", "imu_nan"});
  const FaultOutcome r = runFaultCase(defaultFaultRunParams(kDuration), c);
  expectAsRequired(r);
  EXPECT_GE(r.refused_inputs, c.min_refused);
  ASSERT_FALSE(r.refused_messages.empty());
  // Each refusal names what was wrong.
  for (const auto& m : r.refused_messages) {
    EXPECT_NE(m.find("VioPipeline::add"), std::string::npos) << m;
  }
}

TEST(Faults, BlackFramesBlurAndAShockAreSurvived) {
  const FaultOutcome r = runFaultCase(defaultFaultRunParams(kDuration),
                                      composed({"black_frames", "blur_burst", "shock_3g"}));
  expectAsRequired(r);
}

// The divergence guards: with a speed limit below the sequence's speed (about 1.6 m/s) every
// initialisation is caught at its next keyframes as divergence, reported, and the pipeline
// re-initialises; it never hands out the estimate that broke the guard.
TEST(Faults, AnEstimateBeyondAGuardIsReportedAsDivergenceAndReinitialised) {
  FaultRunParams p = defaultFaultRunParams(kDuration);
  p.pipeline.max_speed = 1.0;
  const FaultOutcome r = runFaultCase(p, FaultCase{});
  EXPECT_FALSE(r.crashed) << r.crash_message;
  EXPECT_EQ(r.non_finite_outputs, 0);
  EXPECT_GE(r.reinitializations, 1);
  bool said = false;
  for (const auto& e : r.events) said |= e.find("diverged") != std::string::npos;
  EXPECT_TRUE(said);
  // The estimate that broke the guard is withheld, at initialisation and after.
  EXPECT_LE(r.max_output_speed, 1.0);
}

// A bias that runs away from the estimate (a 4 m/s^2 step, 300 sigma of the bias walk over
// the sequence): the IMU drags the estimate off what the camera sees, the vision factors
// turn into outliers, and the guard reports divergence and re-initialises instead of
// handing out a trajectory tens of metres off.
TEST(Faults, ABiasThatRunsAwayIsDetectedAsDivergence) {
  const FaultCase c = standardCase("accel_bias_step");
  const FaultOutcome r = runFaultCase(defaultFaultRunParams(kDuration), c);
  EXPECT_FALSE(r.crashed) << r.crash_message;
  EXPECT_EQ(r.non_finite_outputs, 0);
  EXPECT_GE(r.reinitializations, 1);
  EXPECT_TRUE(r.passed) << r.verdict;
}

// A static start (`static_start_30s` of the experiment, with 5 s at rest instead of 30 to keep
// the test short): the body exactly at rest, the image still. The pipeline initialises
// statically after a second, holds the position while at rest (the IMU alone: no parallax,
// so no vision factor constrains it), raises no divergence alarm, and keeps running once
// the body moves off.
TEST(Faults, AStaticStartInitialisesAtRestHoldsStillAndMovesOff) {
  const FaultCase c = staticStartCase(5.0, 8.0);
  const FaultOutcome r = runFaultCase(defaultFaultRunParams(kDuration), c);
  printRest(r);
  expectAsRequired(r);
  EXPECT_NE(r.initialization.find("static start"), std::string::npos) << r.initialization;
  EXPECT_EQ(r.reinitializations, 0);
  EXPECT_GT(r.rest_frames, 60);  // 20 Hz from about 1 s to 5 s
  EXPECT_LE(r.rest_drift_m, c.max_rest_drift_m);
  // The verdict catches a zero-velocity update where the body moves: the same outcome,
  // judged as if the body had never been still, fails.
  FaultCase moving = c;
  moving.rest_from_s = moving.rest_to_s = 0.0;
  FaultOutcome judged = r;
  judgeFaultOutcome(moving, &judged);
  EXPECT_FALSE(judged.passed);
  EXPECT_NE(judged.verdict.find("zero-velocity updates at"), std::string::npos) << judged.verdict;
}

// Pure rotation after an initialisation in flight (`pure_rotation`, shortened): the body
// stops, turns in place by +-40 deg and moves on. No landmark can be triangulated from the
// turn alone; the gyro carries the rotation and the pipeline keeps estimating every frame.
TEST(Faults, PureRotationIsTrackedThroughWithoutDriftOrAlarm) {
  sim::PureRotationParams rot;
  rot.stop_at_s = 4.0;
  rot.stop_s = 1.5;
  rot.out_s = 1.0;
  rot.across_s = 2.0;
  rot.back_s = 1.0;
  const FaultCase c = pureRotationCase(rot, 14.0);
  const FaultOutcome r = runFaultCase(defaultFaultRunParams(kDuration), c);
  printRest(r);
  expectAsRequired(r);
  EXPECT_EQ(r.reinitializations, 0);
  EXPECT_EQ(r.rest_frames, 80);  // every frame of the 4 s turn estimated
  EXPECT_LE(r.rest_drift_m, c.max_rest_drift_m);
}

// Stop and go (`stop_and_go_10s` of the experiment, with 6 s of motion before the stop
// instead of 10): in flight the body slows to rest, stays at rest for 10 s, and moves on. No
// re-initialisation; the smoothed keyframes at rest stay within 1 cm of each other (5.5 mm
// measured) and the speed handed out at rest below 5 cm/s; the motion resumes without a
// jump (the whole run's ATE). The online positions at rest also carry the smoother's
// corrections of the motion before (measured 0.106 m here, 0.034 m after 10 s of motion).
TEST(Faults, StopAndGoHoldsStillAtRestAndMovesOnWithoutARestart) {
  FaultCase c = stopAndGoCase(6.0, 10.0, 5.0);
  c.max_rest_drift_m = 0.15;
  const FaultOutcome r = runFaultCase(defaultFaultRunParams(kDuration), c);
  printRest(r);
  expectAsRequired(r);
  EXPECT_EQ(r.reinitializations, 0);
  EXPECT_GE(r.rest_frames, 195);  // every frame of the 10 s at rest estimated
  EXPECT_LE(r.rest_drift_smoothed_m, 0.01);
  EXPECT_LE(r.rest_max_speed, 0.05);
  ASSERT_TRUE(r.ate_m.has_value());
  EXPECT_LE(*r.ate_m, c.max_ate_m);
}

}  // namespace
}  // namespace mvio
