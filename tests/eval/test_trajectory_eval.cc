// Trajectory evaluation: a hand-worked example, alignments recovering known transforms (and
// posyaw not absorbing roll), interpolation, RPE with a known scale error, NEES on synthetic
// Gaussian errors, the JSON and table, bad options, and `mvio eval` as a user runs it.
#include <array>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <numbers>
#include <random>
#include <string>

#include <sys/wait.h>

#include <fmt/format.h>
#include <gtest/gtest.h>
#include <Eigen/Cholesky>
#include <nlohmann/json.hpp>

#include <mvio/core/error.h>
#include <mvio/eval/trajectory_eval.h>
#include <mvio/io/euroc_writer.h>
#include <mvio/io/trajectory_io.h>

#include "testing/run_cli.h"
#include "testing/temp_dir.h"

namespace mvio::eval {
namespace {

constexpr double kDeg = std::numbers::pi / 180.0;

Mat3 rotZ(double a) { return Eigen::AngleAxisd(a, Vec3::UnitZ()).toRotationMatrix(); }

TrajectoryState state(Timestamp t, const Pose3& T) {
  TrajectoryState x;
  x.t_ns = t;
  x.T_w_b = T;
  return x;
}

// A smooth 3-D motion at 20 Hz: an ellipse with height changes, rotating about all axes.
Trajectory wobbly(std::size_t n, Timestamp t0 = 1'000'000'000) {
  Trajectory out;
  for (std::size_t k = 0; k < n; ++k) {
    const double t = 0.05 * static_cast<double>(k);
    const Vec3 p(5 * std::cos(0.5 * t), 4 * std::sin(0.5 * t), 1 + 0.5 * std::sin(0.3 * t));
    const SO3 R = SO3::exp(Vec3(0.3 * std::sin(0.7 * t), 0.2 * std::cos(0.4 * t), 0.5 * t));
    out.push_back(state(t0 + 50'000'000LL * static_cast<Timestamp>(k), Pose3(R, p)));
  }
  return out;
}

Trajectory transformed(const Trajectory& in, const SimilarityTransform& S) {
  Trajectory out = in;
  for (auto& x : out) x.T_w_b = S.apply(x.T_w_b);
  return out;
}

SimilarityTransform knownTransform(double scale) {
  SimilarityTransform S;
  S.R = SO3::exp(Vec3(0.3, -0.5, 1.2)).matrix();
  S.t = Vec3(10, -4, 2.5);
  S.scale = scale;
  return S;
}

EvalOptions withAlignment(Alignment a, std::vector<double> lengths = {}) {
  EvalOptions o;
  o.alignment = a;
  o.segment_lengths_m = std::move(lengths);
  return o;
}

// Five poses 1 s apart along x, worked by hand (alignment none, segments 1 and 2 m):
//   ground truth p = (k, 0, 0), R = I;
//   estimate     y = 0, 0.1, 0, -0.2, 0 and pose 4 turned by +10 deg of yaw.
// ATE: position errors 0, 0.1, 0, 0.2, 0 -> rmse sqrt(0.05 / 5) = 0.1, mean 0.06, median 0,
//      max 0.2; rotation errors 0, 0, 0, 0, 10 deg -> rmse sqrt(100 / 5) = 4.4721, mean 2.
// RPE 1 m: segments 0-1, 1-2, 2-3, 3-4; the estimated steps in y are +0.1, -0.1, -0.2, +0.2, so
//      translation errors 0.1, 0.1, 0.2, 0.2 -> mean 0.15, median 0.15, rmse sqrt(0.025) =
//      0.15811, mean 15 %; rotation errors 0, 0, 0, 10 -> mean 2.5 deg (all yaw).
// RPE 2 m: segments 0-2, 1-3, 2-4; steps in y 0, -0.3, 0 -> errors 0, 0.3, 0: mean 0.1,
//      median 0, rmse sqrt(0.09 / 3) = 0.17321, mean 5 %; rotation 0, 0, 10 -> mean 3.3333.
// Yaw drift: mean(2.5 / 1, 3.3333 / 2) = 2.0833 deg/m; final yaw error (truth minus estimate)
//      -10 deg. Distance 4 m, duration 4 s.
TEST(Evaluate, HandWorkedExample) {
  const double ys[] = {0, 0.1, 0, -0.2, 0};
  Trajectory gt, est;
  for (int k = 0; k < 5; ++k) {
    const Timestamp t = 1'000'000'000LL * k;
    gt.push_back(state(t, Pose3(SO3(), Vec3(k, 0, 0))));
    const SO3 R = k == 4 ? SO3::fromMatrix(rotZ(10 * kDeg)) : SO3();
    est.push_back(state(t, Pose3(R, Vec3(k, ys[k], 0))));
  }
  const EvalResult r = evaluate(est, gt, withAlignment(Alignment::kNone, {1, 2}));
  EXPECT_EQ(r.matched, 5u);
  EXPECT_NEAR(r.distance_m, 4.0, 1e-12);
  EXPECT_NEAR(r.duration_s, 4.0, 1e-12);
  EXPECT_NEAR(r.ate_m.rmse, 0.1, 1e-12);
  EXPECT_NEAR(r.ate_m.mean, 0.06, 1e-12);
  EXPECT_NEAR(r.ate_m.median, 0.0, 1e-12);
  EXPECT_NEAR(r.ate_m.max, 0.2, 1e-12);
  EXPECT_NEAR(r.rotation_deg.rmse, std::sqrt(20.0), 1e-9);
  EXPECT_NEAR(r.rotation_deg.mean, 2.0, 1e-9);
  ASSERT_EQ(r.rpe.size(), 2u);
  const RpeResult& a = r.rpe[0];
  EXPECT_EQ(a.count, 4u);
  EXPECT_NEAR(a.translation_m.mean, 0.15, 1e-12);
  EXPECT_NEAR(a.translation_m.median, 0.15, 1e-12);
  EXPECT_NEAR(a.translation_m.rmse, std::sqrt(0.025), 1e-12);
  EXPECT_NEAR(a.translation_pct.mean, 15.0, 1e-10);
  EXPECT_NEAR(a.rotation_deg.mean, 2.5, 1e-9);
  EXPECT_NEAR(a.yaw_deg.mean, 2.5, 1e-9);
  const RpeResult& b = r.rpe[1];
  EXPECT_EQ(b.count, 3u);
  EXPECT_NEAR(b.translation_m.mean, 0.1, 1e-12);
  EXPECT_NEAR(b.translation_m.median, 0.0, 1e-12);
  EXPECT_NEAR(b.translation_m.rmse, std::sqrt(0.03), 1e-12);
  EXPECT_NEAR(b.translation_pct.mean, 5.0, 1e-10);
  EXPECT_NEAR(b.rotation_deg.mean, 10.0 / 3.0, 1e-9);
  ASSERT_TRUE(r.yaw_drift_deg_per_m);
  EXPECT_NEAR(*r.yaw_drift_deg_per_m, (2.5 + 10.0 / 6.0) / 2.0, 1e-9);
  EXPECT_NEAR(r.final_yaw_error_deg, -10.0, 1e-9);
  EXPECT_FALSE(r.nees);
  EXPECT_EQ(r.segment_lengths_source, "given");
  // Automatic lengths for 4 m: the short set's 1 and 2 m.
  const EvalResult autom = evaluate(est, gt, withAlignment(Alignment::kNone));
  EXPECT_EQ(autom.segment_lengths_source, "short");
  ASSERT_EQ(autom.rpe.size(), 2u);
  EXPECT_EQ(autom.rpe[1].length_m, 2.0);
}

TEST(Evaluate, Sim3RecoversAKnownSimilarityAndItsScale) {
  const Trajectory est = wobbly(400);
  const SimilarityTransform S = knownTransform(1.7);
  const Trajectory gt = transformed(est, S);
  const EvalResult r = evaluate(est, gt, withAlignment(Alignment::kSim3, {1, 5, 10}));
  EXPECT_NEAR(r.transform.scale, 1.7, 1e-10);
  EXPECT_LT((r.transform.R - S.R).norm(), 1e-10);
  EXPECT_LT((r.transform.t - S.t).norm(), 1e-9);
  EXPECT_LT(r.ate_m.rmse, 1e-9);
  EXPECT_LT(r.rotation_deg.rmse, 1e-7);
  for (const RpeResult& x : r.rpe) {
    EXPECT_GT(x.count, 50u);
    EXPECT_LT(x.translation_pct.max, 1e-7) << x.length_m;
  }
  // SE(3) cannot absorb the scale: large errors remain.
  EXPECT_GT(evaluate(est, gt, withAlignment(Alignment::kSe3)).ate_m.rmse, 0.5);
}

TEST(Evaluate, Se3RecoversAKnownRigidTransform) {
  const Trajectory est = wobbly(300);
  const SimilarityTransform S = knownTransform(1.0);
  const EvalResult r = evaluate(est, transformed(est, S), withAlignment(Alignment::kSe3, {1, 2}));
  EXPECT_EQ(r.transform.scale, 1.0);
  EXPECT_LT((r.transform.R - S.R).norm(), 1e-10);
  EXPECT_LT((r.transform.t - S.t).norm(), 1e-9);
  EXPECT_LT(r.ate_m.rmse, 1e-9);
  EXPECT_LT(r.rotation_deg.rmse, 1e-7);
}

TEST(Evaluate, PosYawRecoversYawAndTranslationButNotRoll) {
  const Trajectory est = wobbly(300);
  SimilarityTransform yaw_shift;
  yaw_shift.R = rotZ(40 * kDeg);
  yaw_shift.t = Vec3(3, -2, 0.7);
  const EvalResult r =
      evaluate(est, transformed(est, yaw_shift), withAlignment(Alignment::kPosYaw));
  EXPECT_NEAR(r.transform.yawDeg(), 40.0, 1e-9);
  EXPECT_LT((r.transform.t - yaw_shift.t).norm(), 1e-9);
  EXPECT_LT(r.ate_m.rmse, 1e-9);
  EXPECT_LT(r.rotation_deg.rmse, 1e-7);

  // A roll of the whole trajectory is observable for a VIO (gravity): posyaw must leave it.
  SimilarityTransform roll = yaw_shift;
  roll.R = rotZ(40 * kDeg) * Eigen::AngleAxisd(5 * kDeg, Vec3::UnitX()).toRotationMatrix();
  const Trajectory gt_roll = transformed(est, roll);
  const EvalResult p = evaluate(est, gt_roll, withAlignment(Alignment::kPosYaw));
  EXPECT_GT(p.rotation_deg.mean, 4.9);  // every pose keeps (at least) the 5 deg of roll
  EXPECT_GT(p.ate_m.rmse, 0.05);
  EXPECT_LT(evaluate(est, gt_roll, withAlignment(Alignment::kSe3)).rotation_deg.rmse, 1e-7);
}

// A rig at rest (2.6 cm of jitter, the estimate 1 cm off in position and 0.5 deg in
// orientation): the positions cannot fix the rotation of the alignment, which then comes from
// the orientations; aligning by the jitter would turn the estimate by up to 180 deg.
TEST(Evaluate, ANearStaticStretchAlignsByTheOrientationsAndDoesNotFlip) {
  std::mt19937 rng(3);
  std::normal_distribution<double> jitter(0.0, 0.01);
  Trajectory gt, est;
  SimilarityTransform truth;  // estimate frame -> ground-truth frame
  truth.R = rotZ(70 * kDeg);
  truth.t = Vec3(2, -1, 0.5);
  for (int k = 0; k < 60; ++k) {
    const Timestamp t = 1'000'000'000 + 50'000'000LL * k;
    const Vec3 p_est(0.3 + jitter(rng), -0.2 + jitter(rng), 1.0 + jitter(rng));
    const SO3 R_est = SO3::exp(Vec3(0.01, -0.02, 0.4));
    est.push_back(state(t, Pose3(R_est, p_est)));
    // The truth: the estimate mapped by `truth`, plus its own centimetre of disagreement.
    const Vec3 p_gt = truth.R * p_est + truth.t + Vec3(jitter(rng), jitter(rng), jitter(rng));
    const SO3 R_gt = SO3::fromMatrix(truth.R) * R_est * SO3::exp(Vec3(0, 0, 0.5 * kDeg));
    gt.push_back(state(t, Pose3(R_gt, p_gt)));
  }
  for (Alignment a : {Alignment::kPosYaw, Alignment::kSe3}) {
    const EvalResult r = evaluate(est, gt, withAlignment(a, {0.01}));
    EXPECT_NEAR(r.transform.yawDeg(), 70.5, 0.2) << alignmentName(a);
    EXPECT_LT(r.rotation_deg.rmse, 0.5) << alignmentName(a);
    EXPECT_LT(r.ate_m.rmse, 0.05) << alignmentName(a);
  }
}

// The NEES anchored at the first pose: an estimate off the truth by a yaw and a translation
// (a VIO's unobservable directions), plus errors zero at the first pose and growing after it,
// drawn from a covariance that grows alike, reads 6 (3 and 3 for its parts), whatever the
// yaw and translation between the two frames.
TEST(Nees, AnchoredAtTheFirstPoseReadsSixForErrorsThatGrowFromIt) {
  std::mt19937 rng(8);
  std::normal_distribution<double> n01(0.0, 1.0);
  const Trajectory gt = wobbly(400);
  SimilarityTransform gauge;  // estimate frame -> truth frame
  gauge.R = rotZ(25 * kDeg);
  gauge.t = Vec3(1.0, -2.0, 0.3);
  Trajectory est;
  for (std::size_t k = 0; k < gt.size(); ++k) {
    // Covariance k q^2 per axis (q^2 at the first pose, whose error is zero).
    const double q = 0.002, sigma = q * std::sqrt(static_cast<double>(k));
    Vec6 e;
    for (int i = 0; i < 6; ++i) e(i) = sigma * n01(rng);
    const Pose3 truth_in_est = gauge.applyInverse(gt[k].T_w_b);
    TrajectoryState x = gt[k];
    x.T_w_b = truth_in_est.retract(-e);  // local(est, truth) = e to first order
    x.pose_covariance = Mat6::Identity() * (q * q * std::max<double>(1.0, static_cast<double>(k)));
    est.push_back(x);
  }
  EvalOptions o = withAlignment(Alignment::kPosYaw, {1.0});
  o.nees_frame = NeesFrame::kFirstPose;
  const EvalResult first = evaluate(est, gt, o);
  ASSERT_TRUE(first.nees);
  EXPECT_NEAR(first.nees->mean, 6.0, 1.5);
  EXPECT_NEAR(first.nees->rotation_mean, 3.0, 1.0);
  EXPECT_NEAR(first.nees->position_mean, 3.0, 1.0);
  EXPECT_EQ(toJson(first)["nees"]["frame"], "first");
  // Without the anchoring (no alignment at all) the yaw and translation are errors.
  o.alignment = Alignment::kNone;
  o.nees_frame = NeesFrame::kAligned;
  const EvalResult raw = evaluate(est, gt, o);
  ASSERT_TRUE(raw.nees);
  EXPECT_GT(raw.nees->mean, 1000.0);
}

TEST(Evaluate, NoneGivesTheRawError) {
  const Trajectory est = wobbly(100);
  SimilarityTransform shift;
  shift.t = Vec3(1, 2, 2);  // |t| = 3
  const Trajectory gt = transformed(est, shift);
  const EvalResult r = evaluate(est, gt, withAlignment(Alignment::kNone));
  EXPECT_NEAR(r.ate_m.rmse, 3.0, 1e-12);
  EXPECT_NEAR(r.ate_m.max, 3.0, 1e-12);
  EXPECT_LT(r.rotation_deg.max, 1e-6);
  EXPECT_LT(r.rpe.front().translation_m.max, 1e-12);  // relative motion is unchanged
  EXPECT_EQ(r.transform.t, Vec3::Zero());
  EXPECT_LT(evaluate(est, gt, withAlignment(Alignment::kSe3)).ate_m.rmse, 1e-9);
}

// Constant linear and angular velocity: linear position and slerp interpolation are exact.
TEST(Associate, InterpolationIsExactAtConstantVelocity) {
  const Vec3 p0(1, 2, 3), v(0.7, -0.3, 0.2), w(0.4, -0.9, 1.3);
  const SO3 R0 = SO3::exp(Vec3(0.2, 0.1, -0.4));
  const auto pose = [&](Timestamp t) {
    const double s = nsToSeconds(t);
    return Pose3(R0 * SO3::exp(w * s), p0 + v * s);
  };
  Trajectory gt, est;
  for (Timestamp t = 0; t <= 4'000'000'000LL; t += 100'000'000LL) gt.push_back(state(t, pose(t)));
  for (Timestamp t = 13'000'000LL; t < 4'000'000'000LL; t += 37'000'001LL) {
    est.push_back(state(t, pose(t)));
  }
  const EvalResult r = evaluate(est, gt, withAlignment(Alignment::kNone, {0.5}));
  EXPECT_EQ(r.matched, est.size());
  EXPECT_EQ(r.skipped_outside + r.skipped_gap, 0u);
  EXPECT_LT(r.ate_m.max, 1e-12);
  EXPECT_LT(r.rotation_deg.max, 1e-9);
  // The endpoints are the samples themselves.
  const Pose3 a = interpolatePose(gt[3], gt[4], gt[3].t_ns);
  EXPECT_EQ(a.translation(), gt[3].T_w_b.translation());
  EXPECT_LT((interpolatePose(gt[3], gt[4], gt[4].t_ns).rotation().matrix() -
             gt[4].T_w_b.rotation().matrix())
                .norm(),
            1e-14);
}

TEST(Associate, SkipsEstimatesOutsideTheSpanAndInGaps) {
  Trajectory gt;
  for (int k = 0; k <= 20; ++k) {
    if (k >= 8 && k <= 11) continue;  // a 0.5 s gap between 0.7 s and 1.2 s
    gt.push_back(state(100'000'000LL * k, Pose3(SO3(), Vec3(k, 0, 0))));
  }
  Trajectory est;
  for (Timestamp t = -50'000'000LL; t <= 2'150'000'000LL; t += 50'000'000LL) {
    est.push_back(state(t, Pose3()));
  }
  const Association a = associate(est, gt, 0.1);
  EXPECT_EQ(a.skipped_outside, 4u);  // -0.05, 2.05, 2.1, 2.15
  EXPECT_EQ(a.skipped_gap, 9u);      // 0.75 ... 1.15
  EXPECT_EQ(a.estimate_index.size() + a.skipped_outside + a.skipped_gap, est.size());
  EXPECT_EQ(associate(est, gt, 0.6).skipped_gap, 0u);
  // At 0.35 s: halfway between x = 3 and x = 4.
  EXPECT_NEAR(a.ground_truth[7].translation().x(), 3.5, 1e-12);
}

// An estimate whose positions are 1.1 times the truth (about the start of a straight line):
// every segment of length d has a translation error of 0.1 d, i.e. 10 %, whatever the rigid
// alignment; Sim(3) removes it.
TEST(Rpe, ConstantScaleErrorGivesThePercentage) {
  Trajectory gt, est;
  for (int k = 0; k <= 300; ++k) {
    const Timestamp t = 50'000'000LL * k;
    const Vec3 p(0.1 * k, 0, 0);
    gt.push_back(state(t, Pose3(SO3(), p)));
    est.push_back(state(t, Pose3(SO3(), 1.1 * p)));
  }
  for (Alignment al : {Alignment::kNone, Alignment::kPosYaw, Alignment::kSe3}) {
    const EvalResult r = evaluate(est, gt, withAlignment(al, {1, 2, 5, 10}));
    ASSERT_EQ(r.rpe.size(), 4u);
    for (const RpeResult& x : r.rpe) {
      EXPECT_EQ(x.count, static_cast<std::size_t>(301 - std::lround(x.length_m / 0.1)))
          << x.length_m;
      EXPECT_NEAR(x.translation_pct.mean, 10.0, 1e-8) << alignmentName(al) << " " << x.length_m;
      EXPECT_NEAR(x.translation_pct.max, 10.0, 1e-8);
      EXPECT_NEAR(x.translation_m.mean, 0.1 * x.length_m, 1e-9);
    }
  }
  const EvalResult s = evaluate(est, gt, withAlignment(Alignment::kSim3, {5}));
  EXPECT_NEAR(s.transform.scale, 1 / 1.1, 1e-12);
  EXPECT_LT(s.rpe[0].translation_pct.max, 1e-8);
}

TEST(Rpe, ChoosesLengthsThatFit) {
  std::string source;
  EXPECT_EQ(chooseSegmentLengths(400, &source), paperSegmentLengths());
  EXPECT_EQ(source, "paper");
  EXPECT_EQ(chooseSegmentLengths(100, &source), (std::vector<double>{10, 40, 90}));
  EXPECT_EQ(chooseSegmentLengths(9, &source), (std::vector<double>{1, 2, 5}));
  EXPECT_EQ(source, "short");
  EXPECT_EQ(chooseSegmentLengths(0.5, &source), (std::vector<double>{0.05, 0.125, 0.25}));
  EXPECT_EQ(source, "fraction");
}

// 6-D pose NEES on synthetic errors: truth = estimate (+) delta, delta ~ N(0, P), with a
// strongly correlated P (rotation-position correlation 0.8). The mean of N = 2000 chi-square(6)
// values has standard deviation sqrt(12 / N) = 0.077; the tolerance 0.35 is 4.5 of them. The
// fraction inside the per-pose 95% bounds has standard deviation sqrt(0.95 0.05 / N) = 0.005
// (tolerance 0.025). With the translation error of the opposite sign (p_est - p_gt) the
// correlated P would give 3 * 2 (1 + 0.8^2) / (1 - 0.8^2) = 27 on average (checked below), so
// the test pins the sign convention.
TEST(Nees, MeanIsSixOnGaussianErrorsWithTheTrueCovariance) {
  std::mt19937_64 rng(42);
  std::normal_distribution<double> normal;
  Mat6 P = Mat6::Zero();
  const Vec6 sigma = (Vec6() << 0.01, 0.02, 0.015, 0.1, 0.05, 0.2).finished();
  for (int i = 0; i < 6; ++i) P(i, i) = sigma(i) * sigma(i);
  for (int i = 0; i < 3; ++i) P(i, i + 3) = P(i + 3, i) = 0.8 * sigma(i) * sigma(i + 3);
  const Mat6 L = P.llt().matrixL();
  const Trajectory base = wobbly(2000);
  Trajectory est = base, gt = base;
  double flipped = 0.0;
  for (std::size_t k = 0; k < est.size(); ++k) {
    Vec6 z;
    for (int i = 0; i < 6; ++i) z(i) = normal(rng);
    const Vec6 delta = L * z;
    est[k].pose_covariance = P;
    gt[k].T_w_b = est[k].T_w_b.retract(delta);
    Vec6 f = delta;
    f.tail<3>() *= -1.0;
    flipped += f.dot(P.ldlt().solve(f)) / static_cast<double>(est.size());
  }
  EXPECT_GT(flipped, 20.0);  // what the opposite sign convention would give
  const EvalResult r = evaluate(est, gt, withAlignment(Alignment::kNone));
  ASSERT_TRUE(r.nees);
  EXPECT_EQ(r.nees->count, 2000u);
  EXPECT_NEAR(r.nees->mean, 6.0, 0.35);
  EXPECT_NEAR(r.nees->fraction_within_95, 0.95, 0.025);
  EXPECT_NEAR(r.nees->lower_95, 1.2373, 1e-4);
  EXPECT_NEAR(r.nees->upper_95, 14.4494, 1e-4);
  ASSERT_TRUE(r.per_pose[10].nees);

  // The same errors with the ground truth in another frame: se3 alignment maps it back into
  // the estimate's frame before the NEES (2000 poses over ~40 m: the fitted transform is
  // accurate to well below the errors).
  const Trajectory gt_moved = transformed(gt, knownTransform(1.0));
  const EvalResult m = evaluate(est, gt_moved, withAlignment(Alignment::kSe3));
  ASSERT_TRUE(m.nees);
  EXPECT_NEAR(m.nees->mean, r.nees->mean, 0.2);
}

TEST(Evaluate, JsonAndTable) {
  Trajectory est = wobbly(200);
  for (auto& x : est) x.pose_covariance = Mat6::Identity() * 1e-2;
  const Trajectory gt = transformed(est, knownTransform(1.0));
  const EvalResult r = evaluate(est, gt, withAlignment(Alignment::kSe3, {1, 1000}));
  const nlohmann::json j = toJson(r);
  for (const char* key : {"ate_rmse_m", "alignment", "rpe", "matched", "distance_m", "duration_s",
                          "rotation_rmse_deg", "nees", "yaw_drift_deg_per_m", "final_yaw_error_deg",
                          "alignment_transform", "skipped_gap"}) {
    EXPECT_TRUE(j.contains(key)) << key;
  }
  EXPECT_EQ(j["alignment"], "se3");
  EXPECT_EQ(j["matched"], 200);
  EXPECT_DOUBLE_EQ(j["ate_rmse_m"].get<double>(), r.ate_m.rmse);
  ASSERT_EQ(j["rpe"].size(), 2u);
  EXPECT_EQ(j["rpe"][0]["length_m"], 1.0);
  EXPECT_GT(j["rpe"][0]["count"].get<int>(), 100);
  EXPECT_TRUE(j["rpe"][0]["translation_rmse_m"].is_number());
  EXPECT_EQ(j["rpe"][1]["count"], 0);  // longer than the trajectory
  EXPECT_TRUE(j["rpe"][1]["translation_rmse_m"].is_null());
  EXPECT_EQ(j["nees"]["count"], 200);
  EXPECT_EQ(j["alignment_transform"]["rotation"].size(), 9u);
  const std::string table = formatTable(r);
  EXPECT_NE(table.find("ATE position [m]"), std::string::npos) << table;
  EXPECT_NE(table.find("no segment"), std::string::npos) << table;
  EXPECT_NE(table.find("pose NEES"), std::string::npos) << table;
  // Without covariances there is no "nees" key.
  EXPECT_FALSE(toJson(evaluate(wobbly(50), wobbly(50))).contains("nees"));
}

TEST(Evaluate, RefusesBadOptionsAndInput) {
  const Trajectory t = wobbly(50);
  EvalOptions o;
  o.max_gap_s = 0;
  EXPECT_THROW(evaluate(t, t, o), InputError);
  o = {};
  o.segment_lengths_m = {1, -2};
  EXPECT_THROW(evaluate(t, t, o), InputError);
  // No overlap in time.
  Trajectory later = t;
  for (auto& x : later) x.t_ns += 1'000'000'000'000LL;
  try {
    evaluate(t, later);
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("only 0 of 50 estimates matched"), std::string::npos)
        << e.what();
  }
  Trajectory unordered = t;
  std::swap(unordered[3], unordered[4]);
  EXPECT_THROW(evaluate(unordered, t), InputError);
  EXPECT_THROW(evaluate({}, t), InputError);
  EXPECT_EQ(parseAlignment("posyaw"), Alignment::kPosYaw);
  EXPECT_FALSE(parseAlignment("SE3"));
}

// ---- `mvio eval` as a user runs it.

using testing::CliResult;
using testing::runCli;

TEST(CliEval, PrintsTheTableAndWritesJson) {
  testing::TempDir dir;
  Trajectory est = wobbly(300);
  for (std::size_t k = 0; k < est.size(); ++k) {
    est[k].T_w_b = est[k].T_w_b.retract(Vec6::Constant(0.01 * std::sin(0.1 * k)));
    est[k].has_velocity_bias = true;
    est[k].pose_covariance = Mat6::Identity() * 1e-3;
  }
  std::vector<GroundTruthState> gt;
  for (const auto& x : transformed(wobbly(300), knownTransform(1.0))) {
    gt.push_back({x.t_ns, x.T_w_b, Vec3::Zero(), ImuBias()});
  }
  const std::string gt_path = (dir.path() / "mav0/state_groundtruth_estimate0/data.csv").string();
  writeEurocGroundTruth(gt_path, gt);
  const std::string est_path = (dir.path() / "est.csv").string();
  writeFullStateCsv(est_path, est);
  const std::string json_path = (dir.path() / "out/metrics.json").string();
  const CliResult r =
      runCli(fmt::format("eval --est '{}' --gt '{}' --align se3 --segments 1,2,5 "
                         "--json '{}'",
                         est_path, gt_path, json_path));
  ASSERT_EQ(r.status, 0) << r.out;
  EXPECT_NE(r.out.find("mvio full state with pose covariance"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("EuRoC ground truth"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("ATE position [m]"), std::string::npos) << r.out;
  std::ifstream in(json_path);
  ASSERT_TRUE(in) << json_path;
  const nlohmann::json j = nlohmann::json::parse(in);
  // The same evaluation in-process, on the files as read back.
  EvalOptions o = withAlignment(Alignment::kSe3, {1, 2, 5});
  const EvalResult want =
      evaluate(readTrajectoryAuto(est_path).states, readTrajectoryAuto(gt_path).states, o);
  EXPECT_DOUBLE_EQ(j["ate_rmse_m"].get<double>(), want.ate_m.rmse);
  EXPECT_GT(want.ate_m.rmse, 1e-3);
  EXPECT_EQ(j["rpe"].size(), 3u);
  EXPECT_EQ(j["matched"], 300);
  EXPECT_TRUE(j.contains("nees"));
  EXPECT_EQ(j["ground_truth"]["format"], "EuRoC ground truth");

  // TUM estimate, posyaw by default, automatic lengths.
  const std::string tum = (dir.path() / "est.txt").string();
  writeTumTrajectory(tum, est);
  const CliResult t = runCli(fmt::format("eval --est '{}' --gt '{}'", tum, gt_path));
  ASSERT_EQ(t.status, 0) << t.out;
  EXPECT_NE(t.out.find("alignment posyaw"), std::string::npos) << t.out;
  EXPECT_NE(t.out.find("no covariances"), std::string::npos) << t.out;
}

TEST(CliEval, BadInputExitsWithTwo) {
  testing::TempDir dir;
  const std::string est = dir.write("est.txt", "1.0 0 0 0 0 0 0 1\n2.0 1 0 0 0 0 0 1\n");
  const std::string bad = dir.write("gt.txt", "1.0 0 0 0 0 0 0 1\n2.0 nan 0 0 0 0 0 1\n");
  CliResult r = runCli(fmt::format("eval --est '{}' --gt '{}'", est, bad));
  EXPECT_EQ(r.status, 2) << r.out;
  EXPECT_NE(r.out.find(bad + ":2: field 'tx'"), std::string::npos) << r.out;
  r = runCli(fmt::format("eval --est '{}' --gt '{}' --align affine", est, est));
  EXPECT_EQ(r.status, 2) << r.out;
  r = runCli(fmt::format("eval --est '{}' --gt '{}' --segments 1,x", est, est));
  EXPECT_EQ(r.status, 2) << r.out;
  EXPECT_NE(r.out.find("'x' is not a positive length"), std::string::npos) << r.out;
  const std::string later = dir.write("later.txt", "5.0 0 0 0 0 0 0 1\n6.0 1 0 0 0 0 0 1\n");
  r = runCli(fmt::format("eval --est '{}' --gt '{}'", est, later));
  EXPECT_EQ(r.status, 2) << r.out;
  EXPECT_NE(r.out.find("matched the ground truth"), std::string::npos) << r.out;
}

}  // namespace
}  // namespace mvio::eval
