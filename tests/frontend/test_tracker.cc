// The front-end: on rendered frames of the simulated scenario (known geometry) tracked
// points land on the true reprojections of their first pixel; the gyro rotation seeds KLT in
// the right direction; epipolar outliers go and inliers stay (pure rotation too); track ids
// are unique and stable and new corners fill empty cells; black frames and bad input do not
// break it; and on real EuRoC MH_05 frames it keeps its tracks, fast.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <functional>
#include <map>
#include <memory>
#include <numeric>
#include <optional>
#include <random>
#include <set>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include <mvio/core/error.h>
#include <mvio/frontend/feature_tracker.h>
#include <mvio/frontend/outlier_rejection.h>
#include <mvio/io/dataset.h>
#include <mvio/io/image_io.h>
#include <mvio/sim/renderer.h>

namespace mvio::frontend {
namespace {

double quantile(std::vector<double> v, double q) {
  if (v.empty()) return std::nan("");
  std::sort(v.begin(), v.end());
  const auto i = static_cast<std::size_t>(q * static_cast<double>(v.size() - 1) + 0.5);
  return v[std::min(i, v.size() - 1)];
}

double mean(const std::vector<double>& v) {
  return v.empty() ? std::nan("") : std::accumulate(v.begin(), v.end(), 0.0) / v.size();
}

// ---------------------------------------------------------------------------------------
// The simulated scenario, rendered.

constexpr Timestamp kFrameNs = 50'000'000;  // 20 Hz

struct Sim {
  sim::VioScenarioParams params;
  sim::VioScenario scenario;
  sim::Scene scene;
  std::shared_ptr<const PinholeRadtan> camera;
  sim::Renderer renderer;

  Sim()
      : params([] {
          sim::VioScenarioParams p;
          p.duration_s = 12.0;
          p.num_landmarks = 1;  // the rendered room is the scene; landmarks are not used
          return p;
        }()),
        scenario(sim::makeVioScenario(params)),
        scene(sim::sceneParamsFor(params)),
        camera(std::make_shared<PinholeRadtan>(sim::scenarioCamera(params))),
        renderer(*camera) {}

  Pose3 pose(Timestamp t) const { return sim::cameraPose(scenario, t); }
  GrayImage render(const Pose3& T_w_c, std::uint64_t index) const {
    return renderer.render(scene, T_w_c, sim::frameNoiseSeed(7, static_cast<std::int64_t>(index)));
  }
  GrayImage frame(Timestamp t, std::uint64_t index) const { return render(pose(t), index); }
  // R_prev_cur of the camera between two times.
  SO3 rotation(Timestamp prev, Timestamp cur) const {
    return pose(prev).rotation().inverse() * pose(cur).rotation();
  }
  // Where the surface point seen at uv0 from T0 appears from T1.
  std::optional<Vec2> reproject(const Vec2& uv0, const Pose3& T0, const Pose3& T1) const {
    Vec3 f;
    if (camera->unproject(uv0, &f) != ProjectionStatus::kOk) return std::nullopt;
    const auto hit = scene.intersect(T0.translation(), T0.rotation() * f);
    if (!hit) return std::nullopt;
    Vec2 uv;
    if (camera->project(T1.inverse() * hit->point, &uv) != ProjectionStatus::kOk) {
      return std::nullopt;
    }
    return uv;
  }
};

const Sim& sim() {
  static const Sim s;
  return s;
}

// Frames at 20 Hz from `start`, every `step`-th one.
struct Sequence {
  std::vector<Timestamp> t;
  std::vector<GrayImage> images;
};
Sequence renderSequence(Timestamp start, int frames, int step = 1) {
  Sequence s;
  for (int k = 0; k < frames; ++k) {
    const Timestamp t = start + static_cast<Timestamp>(k * step) * kFrameNs;
    s.t.push_back(t);
    s.images.push_back(sim().frame(t, static_cast<std::uint64_t>(k * step)));
  }
  return s;
}

// Errors of every feature against the truth: its first pixel back-projected onto the
// scene and projected into the current frame.
struct Accuracy {
  std::vector<double> errors;        // tracked features (age >= 1), all frames
  std::vector<double> per_frame;     // features per frame after the first
  std::vector<double> cells_filled;  // fraction of grid cells with a feature
  double ms_median = 0;
};

Accuracy runAndScore(const Sequence& seq, const FrontendParams& params, bool with_rotation) {
  const Sim& s = sim();
  FeatureTracker tracker(params, s.camera);
  struct First {
    Vec2 uv;
    Pose3 T;
  };
  std::map<std::uint64_t, First> first;
  Accuracy a;
  std::vector<double> ms;
  for (std::size_t k = 0; k < seq.t.size(); ++k) {
    std::optional<SO3> R;
    if (with_rotation && k > 0) R = s.rotation(seq.t[k - 1], seq.t[k]);
    const FrameResult r = tracker.track(seq.t[k], seq.images[k], R);
    ms.push_back(r.ms);
    const Pose3 T = s.pose(seq.t[k]);
    std::vector<int> cells(static_cast<std::size_t>(params.grid_cols * params.grid_rows), 0);
    for (const Feature& f : r.features) {
      const int c = std::min(params.grid_cols - 1,
                             static_cast<int>(f.uv.x() * params.grid_cols / s.camera->width()));
      const int row = std::min(params.grid_rows - 1,
                               static_cast<int>(f.uv.y() * params.grid_rows / s.camera->height()));
      ++cells[static_cast<std::size_t>(row * params.grid_cols + c)];
      if (f.age == 0) {
        first[f.track] = First{f.uv, T};
        continue;
      }
      const auto it = first.find(f.track);
      if (it == first.end()) {
        ADD_FAILURE() << "track " << f.track << " has age " << f.age << " but was never new";
        continue;
      }
      const auto truth = s.reproject(it->second.uv, it->second.T, T);
      if (truth) a.errors.push_back((f.uv - *truth).norm());
    }
    if (k > 0) {
      a.per_frame.push_back(static_cast<double>(r.features.size()));
      a.cells_filled.push_back(static_cast<double>(std::count_if(cells.begin(), cells.end(),
                                                                 [](int n) { return n > 0; })) /
                               static_cast<double>(cells.size()));
    }
  }
  a.ms_median = quantile(ms, 0.5);
  return a;
}

// (a) 2 s of rendered frames: tracked points stay on the true reprojection of their first
// pixel, with enough features spread over the grid.
TEST(FrontendRendered, TracksLandOnTrueReprojections) {
  const Sequence seq = renderSequence(secondsToNs(1.0), 40);
  const FrontendParams params;
  for (const bool with_rotation : {false, true}) {
    const Accuracy a = runAndScore(seq, params, with_rotation);
    const double median = quantile(a.errors, 0.5), p95 = quantile(a.errors, 0.95);
    std::printf(
        "rendered, %s rotation prior: %zu tracked points, error median %.3f px, 95%% %.3f px, "
        "max %.3f px; features per frame min %.0f mean %.1f; cells filled mean %.2f; "
        "%.2f ms per frame (median)\n",
        with_rotation ? "with" : "without", a.errors.size(), median, p95, quantile(a.errors, 1.0),
        quantile(a.per_frame, 0.0), mean(a.per_frame), mean(a.cells_filled), a.ms_median);
    EXPECT_GT(a.errors.size(), 3000u);
    EXPECT_LT(median, 0.2);
    EXPECT_LT(p95, 1.5);
    EXPECT_GT(quantile(a.per_frame, 0.0), 80.0);
    EXPECT_GT(quantile(a.cells_filled, 0.0), 0.75);
  }
  // Without the refinement against reference patches, translational KLT drifts.
  FrontendParams klt_only;
  klt_only.refine_to_reference = false;
  const Accuracy a = runAndScore(seq, params, false), b = runAndScore(seq, klt_only, false);
  std::printf("rendered, KLT alone: error median %.3f px, 95%% %.3f px\n", quantile(b.errors, 0.5),
              quantile(b.errors, 0.95));
  EXPECT_LT(quantile(a.errors, 0.5), 0.6 * quantile(b.errors, 0.5));
  EXPECT_LT(quantile(a.errors, 0.95), 0.6 * quantile(b.errors, 0.95));
}

// (b) The rotation prior: with frames 0.25 s apart and a small pyramid KLT needs the
// prediction; the true R_prev_cur helps, its inverse (the wrong direction) hurts.
TEST(FrontendRendered, RotationPriorSeedsKlt) {
  const Sim& s = sim();
  FrontendParams params;
  params.pyramid_levels = 1;
  params.backward_pyramid_levels = 1;
  params.klt_window = 15;
  params.min_features_ok = 0;
  enum Mode { kNone, kTrue, kInverse };
  int good[3] = {0, 0, 0}, tracked[3] = {0, 0, 0};
  double flow = 0.0;
  int pairs = 0;
  for (int k = 0; k < 6; ++k) {
    const Timestamp t0 = secondsToNs(1.0 + 1.7 * k), t1 = t0 + 5 * kFrameNs;
    const GrayImage a = s.frame(t0, 1000 + 2 * k), b = s.frame(t1, 1001 + 2 * k);
    const Pose3 T0 = s.pose(t0), T1 = s.pose(t1);
    const SO3 R = s.rotation(t0, t1);
    ++pairs;
    for (const Mode mode : {kNone, kTrue, kInverse}) {
      FeatureTracker tracker(params, s.camera);
      const FrameResult r0 = tracker.track(t0, a);
      std::map<std::uint64_t, Vec2> start;
      for (const Feature& f : r0.features) start[f.track] = f.uv;
      std::optional<SO3> prior;
      if (mode == kTrue) prior = R;
      if (mode == kInverse) prior = R.inverse();
      const FrameResult r1 = tracker.track(t1, b, prior);
      for (const Feature& f : r1.features) {
        if (f.age == 0) continue;
        ++tracked[mode];
        const auto truth = s.reproject(start.at(f.track), T0, T1);
        if (truth && (f.uv - *truth).norm() < 0.5) ++good[mode];
        if (mode == kNone && truth) flow += (*truth - start.at(f.track)).norm();
      }
    }
  }
  std::printf(
      "rotation prior, %d pairs 0.25 s apart (mean flow %.1f px): within 0.5 px of the truth "
      "without prior %d (of %d tracked), true prior %d (%d), inverse prior %d (%d)\n",
      pairs, flow / std::max(1, tracked[kNone]), good[kNone], tracked[kNone], good[kTrue],
      tracked[kTrue], good[kInverse], tracked[kInverse]);
  EXPECT_GT(good[kTrue], good[kNone] + good[kNone] / 5);
  EXPECT_LT(good[kInverse], good[kNone]);
  EXPECT_LT(good[kInverse], good[kTrue] / 2);
}

// The predicted pixel after a pure rotation is the true one (this fixes the direction).
TEST(FrontendRendered, PredictPixelUnderPureRotation) {
  const Sim& s = sim();
  const Pose3 T0 = s.pose(secondsToNs(2.0));
  const SO3 dR = SO3::exp(Vec3(0.03, -0.05, 0.08));  // R_prev_cur
  const Pose3 T1(T0.rotation() * dR, T0.translation());
  int checked = 0;
  for (double u = 50; u < 740; u += 60) {
    for (double v = 40; v < 470; v += 60) {
      const auto truth = s.reproject(Vec2(u, v), T0, T1);
      if (!truth) continue;
      const auto pred = predictPixel(*s.camera, Vec2(u, v), dR);
      ASSERT_TRUE(pred);
      EXPECT_LT((*pred - *truth).norm(), 1e-6);
      const auto wrong = predictPixel(*s.camera, Vec2(u, v), dR.inverse());
      ASSERT_TRUE(wrong);
      EXPECT_GT((*wrong - *truth).norm(), 10.0);
      ++checked;
    }
  }
  EXPECT_GT(checked, 50);
  // The body-to-camera conversion: camera orientations R_w_c = R_w_b R_b_c.
  const SO3 R_b_c = s.scenario.T_b_c.rotation();
  const SO3 Rwb0 = SO3::exp(Vec3(0.1, 0.2, 0.3)), Rwb1 = SO3::exp(Vec3(0.15, 0.1, 0.4));
  const SO3 expected = (Rwb0 * R_b_c).inverse() * (Rwb1 * R_b_c);
  EXPECT_LT(
      (cameraRotationFromBody(Rwb0.inverse() * Rwb1, R_b_c).matrix() - expected.matrix()).norm(),
      1e-12);
}

// ---------------------------------------------------------------------------------------
// (c) Outlier rejection.

struct Matches {
  std::vector<Vec2> prev, cur;
  std::vector<bool> outlier;
};

// Points 2-12 m in front of the previous camera, seen from a camera moved by (R_prev_cur,
// t); pixel noise 0.3 px (f = 450); outliers moved 3-20 px across their epipolar line.
Matches syntheticMatches(const SO3& R_prev_cur, const Vec3& p_prev_cur, int n, double outliers,
                         std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> U(-1.0, 1.0);
  std::normal_distribution<double> N(0.0, 0.3 / 450.0);
  Matches m;
  const Mat3 R_cp = R_prev_cur.matrix().transpose();
  const Vec3 t_cp = -(R_cp * p_prev_cur);  // x_cur = R_cp x_prev + t_cp
  while (static_cast<int>(m.prev.size()) < n) {
    // The draws in a fixed order (the one g++ chose for the unsequenced arguments), so
    // that every compiler makes the same matches.
    const double uy = U(rng), ux = U(rng);
    const Vec3 X(ux * 0.7, uy * 0.5, 1.0);
    const Vec3 P = X * (7.0 + 5.0 * U(rng));
    const Vec3 Q = R_cp * P + t_cp;
    if (Q.z() < 0.5) continue;
    Vec2 a = P.head<2>() / P.z(), b = Q.head<2>() / Q.z();
    if (std::abs(b.x()) > 0.8 || std::abs(b.y()) > 0.55) continue;
    const auto n2 = [&] {
      const double y = N(rng), x = N(rng);
      return Vec2(x, y);
    };
    a += n2();
    b += n2();
    const bool out = static_cast<double>(m.prev.size()) < outliers * n;
    if (out) {
      // Across the epipolar line l = t x (R a) (pure rotation: any direction).
      const Vec3 l = t_cp.cross(R_cp * Vec3(a.x(), a.y(), 1.0));
      Vec2 dir = Vec2(l.head<2>().normalized());
      if (!(l.head<2>().norm() > 1e-12)) {
        const double y = U(rng), x = U(rng);
        dir = Vec2(x, y).normalized();
      }
      const double sign = U(rng) < 0 ? -1.0 : 1.0;
      b += dir * ((3.0 + 17.0 * (0.5 + 0.5 * U(rng))) / 450.0) * sign;
    }
    m.prev.push_back(a);
    m.cur.push_back(b);
    m.outlier.push_back(out);
  }
  return m;
}

struct Score {
  int inliers_kept = 0, inliers = 0, outliers_rejected = 0, outliers = 0;
};
Score score(const Matches& m, const std::vector<std::uint8_t>& mask) {
  Score s;
  for (std::size_t i = 0; i < m.prev.size(); ++i) {
    if (m.outlier[i]) {
      ++s.outliers;
      s.outliers_rejected += mask[i] ? 0 : 1;
    } else {
      ++s.inliers;
      s.inliers_kept += mask[i] ? 1 : 0;
    }
  }
  return s;
}

TEST(FrontendRansac, KnownRotationRejectsOutliersKeepsInliers) {
  RansacOptions o;
  o.threshold = 1.0 / 450.0;
  for (std::uint64_t seed = 1; seed <= 20; ++seed) {
    const SO3 R = SO3::exp(Vec3(0.02, -0.05, 0.03) * static_cast<double>(seed % 4));
    const Vec3 p = Vec3(0.3, -0.1, 0.5 * static_cast<double>(seed % 3) - 0.4).normalized() * 0.3;
    const Matches m = syntheticMatches(R, p, 150, 0.2, seed);
    std::vector<std::uint8_t> mask;
    const RansacResult r = ransacKnownRotation(m.prev, m.cur, R, o, &mask);
    const Score s = score(m, mask);
    ASSERT_TRUE(r.estimated);
    EXPECT_FALSE(r.pure_rotation);
    EXPECT_EQ(s.outliers_rejected, s.outliers) << "seed " << seed;
    EXPECT_GE(s.inliers_kept, s.inliers * 97 / 100) << "seed " << seed;
    // The direction of x_cur = R_cp x_prev + t: t = -R_cp p.
    const Vec3 t = -(R.matrix().transpose() * p).normalized();
    EXPECT_GT(std::abs(r.t_dir.dot(t)), std::cos(3.0 * M_PI / 180.0)) << "seed " << seed;

    std::vector<std::uint8_t> mask_e;
    const RansacResult re = ransacEssential(m.prev, m.cur, o, &mask_e);
    const Score se = score(m, mask_e);
    ASSERT_TRUE(re.estimated);
    EXPECT_GE(se.outliers_rejected, se.outliers * 95 / 100) << "seed " << seed;
    EXPECT_GE(se.inliers_kept, se.inliers * 93 / 100) << "seed " << seed;
  }
}

TEST(FrontendRansac, PureRotationKeepsEverythingConsistent) {
  RansacOptions o;
  o.threshold = 1.0 / 450.0;
  for (std::uint64_t seed = 1; seed <= 10; ++seed) {
    const SO3 R = SO3::exp(Vec3(0.03, 0.04, -0.02) * static_cast<double>(seed % 3));
    for (const double translation : {0.0, 1e-4}) {
      const Matches clean = syntheticMatches(R, Vec3(0, 0, translation), 150, 0.0, seed);
      std::vector<std::uint8_t> mask;
      const RansacResult r = ransacKnownRotation(clean.prev, clean.cur, R, o, &mask);
      EXPECT_GE(r.inliers, 147) << "seed " << seed;
      const RansacResult re = ransacEssential(clean.prev, clean.cur, o, &mask);
      EXPECT_GE(re.inliers, 140) << "seed " << seed;

      const Matches dirty = syntheticMatches(R, Vec3(0, 0, translation), 150, 0.2, seed);
      ransacKnownRotation(dirty.prev, dirty.cur, R, o, &mask);
      const Score s = score(dirty, mask);
      EXPECT_GE(s.inliers_kept, s.inliers * 98 / 100) << "seed " << seed;
      // With t free, an outlier moved along the (arbitrary) epipolar line of some sampled t
      // fits it: only most outliers can go.
      EXPECT_GE(s.outliers_rejected, s.outliers * 6 / 10) << "seed " << seed;
    }
  }
  // Too few points: nothing is estimated and everything kept.
  const Matches few = syntheticMatches(SO3(), Vec3(0.1, 0, 0), 5, 0.4, 3);
  std::vector<std::uint8_t> mask;
  EXPECT_FALSE(ransacKnownRotation(few.prev, few.cur, SO3(), o, &mask).estimated);
  EXPECT_EQ(std::count(mask.begin(), mask.end(), 1), 5);
}

TEST(FrontendRansac, SampsonDistanceIsPixelDistanceAcrossTheLine) {
  // Sideways translation: epipolar lines horizontal; a vertical offset of d is d across.
  const Vec3 t(1, 0, 0);
  const Vec2 x(0.1, 0.2);
  EXPECT_NEAR(sampsonDistance(x, x + Vec2(0.3, 0.0), Mat3::Identity(), t), 0.0, 1e-12);
  // Sampson distance is the first-order geometric distance, half the offset split between
  // the two images: d / sqrt(2).
  EXPECT_NEAR(sampsonDistance(x, x + Vec2(0.0, 0.01), Mat3::Identity(), t), 0.01 / std::sqrt(2.0),
              1e-6);
}

// In the tracker: patches of the second frame shifted across the epipolar lines make
// tracks that KLT follows happily; RANSAC drops them and keeps the rest.
TEST(FrontendRendered, CorruptedPatchesAreRejected) {
  const Sim& s = sim();
  const Timestamp t0 = secondsToNs(3.0), t1 = t0 + 2 * kFrameNs;
  const Pose3 T0 = s.pose(t0), T1 = s.pose(t1);
  const GrayImage a = s.frame(t0, 500);
  GrayImage b = s.frame(t1, 501);
  const GrayImage clean_b = b;
  // True epipolar geometry, to shift each block across its epipolar lines.
  const Pose3 T_cur_prev = T1.inverse() * T0;
  const Mat3 R_cp = T_cur_prev.rotation().matrix();
  const Vec3 t_cp = T_cur_prev.translation();
  const int half = 40;
  std::vector<Vec2> centres = {{150, 120}, {600, 120}, {150, 360}, {600, 360},
                               {376, 90},  {376, 390}, {260, 240}, {490, 240}};
  for (const Vec2& c : centres) {
    const Vec3 l = t_cp.cross(R_cp * Vec3((c.x() - 376) / 450, (c.y() - 240) / 450, 1.0));
    const Vec2 dir = l.head<2>().normalized();
    const int dx = static_cast<int>(std::lround(8.0 * dir.x())),
              dy = static_cast<int>(std::lround(8.0 * dir.y()));
    for (int y = static_cast<int>(c.y()) - half; y < static_cast<int>(c.y()) + half; ++y) {
      for (int x = static_cast<int>(c.x()) - half; x < static_cast<int>(c.x()) + half; ++x) {
        b.at(x, y) = clean_b.at(x - dx, y - dy);
      }
    }
  }
  auto run = [&](double threshold_px, bool with_rotation, int* rejected) {
    FrontendParams p;
    p.ransac_threshold_px = threshold_px;
    FeatureTracker tracker(p, s.camera);
    const FrameResult r0 = tracker.track(t0, a);
    std::map<std::uint64_t, Vec2> start;
    for (const Feature& f : r0.features) start[f.track] = f.uv;
    const FrameResult r1 =
        tracker.track(t1, b, with_rotation ? std::optional<SO3>(s.rotation(t0, t1)) : std::nullopt);
    *rejected = r1.rejected_ransac;
    int bad = 0, good = 0;
    for (const Feature& f : r1.features) {
      if (f.age == 0) continue;
      const auto truth = s.reproject(start.at(f.track), T0, T1);
      if (!truth) continue;
      const double e = (f.uv - *truth).norm();
      bad += e > 3.0 ? 1 : 0;
      good += e < 0.5 ? 1 : 0;
    }
    return std::pair<int, int>(bad, good);
  };
  int rej_off = 0;
  const auto [bad_off, good_off] = run(1e6, true, &rej_off);  // RANSAC in effect off
  EXPECT_GE(bad_off, 8) << "the corrupted patches should make wrong tracks";
  for (const bool with_rotation : {true, false}) {
    int rej = 0;
    const auto [bad, good] = run(1.0, with_rotation, &rej);
    std::printf(
        "corrupted patches (%s rotation): without RANSAC %d wrong (> 3 px) and %d good tracks; "
        "with RANSAC %d wrong, %d good, %d rejected\n",
        with_rotation ? "known" : "unknown", bad_off, good_off, bad, good, rej);
    EXPECT_LE(bad, 1);
    EXPECT_GE(good, good_off * 95 / 100);
  }
}

// A camera that only rotates: nothing is rejected, with or without the rotation.
TEST(FrontendRendered, PureRotationKeepsTracks) {
  const Sim& s = sim();
  const Pose3 T0 = s.pose(secondsToNs(5.0));
  const SO3 dR = SO3::exp(Vec3(0.01, 0.02, -0.015));
  const Pose3 T1(T0.rotation() * dR, T0.translation());
  const GrayImage a = s.render(T0, 600), b = s.render(T1, 601);
  for (const bool with_rotation : {true, false}) {
    FeatureTracker tracker(FrontendParams(), s.camera);
    const FrameResult r0 = tracker.track(0, a);
    const FrameResult r1 =
        tracker.track(kFrameNs, b, with_rotation ? std::optional<SO3>(dR) : std::nullopt);
    std::printf("pure rotation (%s rotation): %d tracked of %zu, %d rejected by RANSAC\n",
                with_rotation ? "known" : "unknown", r1.tracked, r0.features.size(),
                r1.rejected_ransac);
    EXPECT_EQ(r1.state, TrackingState::kTracking);
    EXPECT_LE(r1.rejected_ransac, static_cast<int>(r0.features.size()) / 20);
    EXPECT_GE(r1.tracked, static_cast<int>(r0.features.size()) * 9 / 10);
  }
}

// ---------------------------------------------------------------------------------------
// (d) Track ids and detection.

TEST(FrontendRendered, TrackIdsAreUniqueAndStable) {
  const Sequence seq = renderSequence(secondsToNs(6.0), 12, 2);  // faster motion: more churn
  FeatureTracker tracker(FrontendParams(), sim().camera);
  std::map<std::uint64_t, Feature> last;
  std::set<std::uint64_t> ended;
  std::uint64_t max_id = 0;
  int new_total = 0, ended_total = 0;
  for (std::size_t k = 0; k < seq.t.size(); ++k) {
    const std::optional<SO3> R =
        k > 0 ? std::optional<SO3>(sim().rotation(seq.t[k - 1], seq.t[k])) : std::nullopt;
    const FrameResult r = tracker.track(seq.t[k], seq.images[k], R);
    std::map<std::uint64_t, Feature> now;
    std::uint64_t max_now = max_id;
    for (const Feature& f : r.features) {
      EXPECT_TRUE(now.emplace(f.track, f).second) << "id " << f.track << " twice in a frame";
      EXPECT_FALSE(ended.count(f.track)) << "id " << f.track << " reused";
      EXPECT_GT(f.track, 0u);
      if (f.age == 0) {
        EXPECT_GT(f.track, max_id) << "a new feature must get a new id";
        ++new_total;
      } else {
        const auto it = last.find(f.track);
        ASSERT_NE(it, last.end()) << "tracked id " << f.track << " was not in the last frame";
        EXPECT_EQ(f.age, it->second.age + 1);
        EXPECT_LT((f.uv - it->second.uv).norm(), 80.0);
      }
      max_now = std::max(max_now, f.track);
    }
    EXPECT_EQ(r.tracked + r.detected, static_cast<int>(r.features.size()));
    for (const auto& [id, f] : last) {
      if (!now.count(id)) {
        ended.insert(id);
        ++ended_total;
      }
    }
    max_id = max_now;
    last = std::move(now);
  }
  std::printf("ids: %d new, %d ended over %zu frames\n", new_total, ended_total, seq.t.size());
  EXPECT_GT(ended_total, 20);
}

TEST(FrontendRendered, NewFeaturesFillEmptyCells) {
  const Sim& s = sim();
  const Pose3 T = s.pose(secondsToNs(4.0));
  const GrayImage full = s.render(T, 700);
  GrayImage half = full;
  for (int y = 0; y < half.height; ++y) {
    for (int x = 0; x < half.width / 2; ++x) half.at(x, y) = 128;
  }
  const FrontendParams params;
  FeatureTracker tracker(params, s.camera);
  const FrameResult r0 = tracker.track(0, half);
  for (const Feature& f : r0.features) EXPECT_GE(f.uv.x(), 376.0 - 12.0);
  EXPECT_GT(r0.features.size(), 60u);
  const FrameResult r1 = tracker.track(kFrameNs, s.render(T, 701));
  const int cells = params.grid_cols * params.grid_rows;
  const int quota = params.max_features / cells;
  std::vector<int> per_cell(static_cast<std::size_t>(cells), 0);
  int left_new = 0, right_new = 0;
  for (const Feature& f : r1.features) {
    const int cell = static_cast<int>(f.uv.y() * params.grid_rows / 480) * params.grid_cols +
                     static_cast<int>(f.uv.x() * params.grid_cols / 752);
    ++per_cell[static_cast<std::size_t>(cell)];
    if (f.age > 0) continue;
    (f.uv.x() < 376.0 ? left_new : right_new) += 1;
  }
  int left_full = 0, right_full = 0;
  for (int cell = 0; cell < cells; ++cell) {
    const bool left = cell % params.grid_cols < params.grid_cols / 2;
    const bool filled = per_cell[static_cast<std::size_t>(cell)] >= quota;
    (left ? left_full : right_full) += filled ? 1 : 0;
  }
  std::printf(
      "half-blank frame: %zu features; next frame: %d tracked, %d evicted, %d new on the left, "
      "%d new on the right; cells with their quota (%d): %d left, %d right\n",
      r0.features.size(), r1.tracked, r1.evicted, left_new, right_new, quota, left_full,
      right_full);
  // Spread first: the empty half gets its quota in (nearly) every cell, the young tracks of
  // the crowded half make room (the budget is full), and no cell drops below its quota.
  EXPECT_GE(left_full, cells / 2 - 2);
  EXPECT_GE(right_full, cells / 2 - 2);
  EXPECT_GT(left_new, 4 * right_new);
  EXPECT_EQ(r1.tracked + r1.evicted + r1.lost_klt + r1.rejected_fb + r1.rejected_ransac + r1.merged,
            static_cast<int>(r0.features.size()));
  EXPECT_GE(r1.tracked, cells / 2 * quota);
  EXPECT_LE(r1.features.size(), static_cast<std::size_t>(params.max_features));
}

// ---------------------------------------------------------------------------------------
// (e) Black frames and bad input.

TEST(FrontendRendered, BlackFrameThenRecovery) {
  const Sim& s = sim();
  FeatureTracker tracker(FrontendParams(), s.camera);
  const Timestamp t0 = secondsToNs(2.0);
  const FrameResult r0 = tracker.track(t0, s.frame(t0, 0));
  EXPECT_EQ(r0.state, TrackingState::kInitializing);
  EXPECT_TRUE(r0.ok());
  const FrameResult black = tracker.track(t0 + kFrameNs, GrayImage(752, 480, 0));
  EXPECT_EQ(black.state, TrackingState::kLost);
  EXPECT_FALSE(black.ok());
  EXPECT_LE(black.features.size(), 5u);
  // A uniform grey frame with sensor noise gives no corners either.
  GrayImage grey(752, 480, 128);
  std::mt19937 rng(3);
  std::normal_distribution<double> noise(0.0, 2.0);
  for (auto& px : grey.pixels) px = static_cast<std::uint8_t>(std::lround(128.0 + noise(rng)));
  const FrameResult g = tracker.track(t0 + 2 * kFrameNs, grey);
  EXPECT_LE(g.features.size(), 5u);
  EXPECT_FALSE(g.ok());
  const FrameResult r1 = tracker.track(t0 + 3 * kFrameNs, s.frame(t0 + 3 * kFrameNs, 3));
  EXPECT_GT(r1.features.size(), 100u);
  const FrameResult r2 = tracker.track(t0 + 4 * kFrameNs, s.frame(t0 + 4 * kFrameNs, 4));
  EXPECT_EQ(r2.state, TrackingState::kTracking);
  EXPECT_GT(r2.tracked, 100);
  // After reset() everything is new, with new ids.
  std::uint64_t max_id = 0;
  for (const Feature& f : r2.features) max_id = std::max(max_id, f.track);
  tracker.reset();
  const FrameResult r3 = tracker.track(t0 + 5 * kFrameNs, s.frame(t0 + 5 * kFrameNs, 5));
  EXPECT_EQ(r3.state, TrackingState::kInitializing);
  EXPECT_EQ(r3.tracked, 0);
  for (const Feature& f : r3.features) EXPECT_GT(f.track, max_id);
}

TEST(FrontendInput, BadImagesAndParameters) {
  FeatureTracker tracker(FrontendParams(), sim().camera);
  EXPECT_THROW(tracker.track(0, GrayImage()), InputError);
  EXPECT_THROW(tracker.track(0, GrayImage(640, 480, 0)), InputError);
  GrayImage broken(752, 480, 0);
  broken.pixels.resize(100);
  EXPECT_THROW(tracker.track(0, broken), InputError);
  tracker.track(10, GrayImage(752, 480, 0));
  EXPECT_THROW(tracker.track(10, GrayImage(752, 480, 0)), InputError);  // same timestamp
  FrontendParams bad;
  bad.klt_window = 20;
  EXPECT_THROW(FeatureTracker(bad, sim().camera), InputError);
  bad = FrontendParams();
  bad.max_features = 0;
  EXPECT_THROW(bad.validate(), InputError);
  bad = FrontendParams();
  bad.backward_pyramid_levels = 5;
  EXPECT_THROW(bad.validate(), InputError);
}

TEST(FrontendRendered, Deterministic) {
  const Sequence seq = renderSequence(secondsToNs(8.0), 5);
  std::vector<std::vector<Feature>> runs[2];
  const int saved = threads();
  for (int r = 0; r < 2; ++r) {
    auto& run = runs[r];
    setThreads(r + 1);  // one thread, then two: the same result
    FeatureTracker tracker(FrontendParams(), sim().camera);
    for (std::size_t k = 0; k < seq.t.size(); ++k) {
      run.push_back(tracker.track(seq.t[k], seq.images[k]).features);
    }
  }
  setThreads(saved);
  for (std::size_t k = 0; k < runs[0].size(); ++k) {
    ASSERT_EQ(runs[0][k].size(), runs[1][k].size());
    for (std::size_t i = 0; i < runs[0][k].size(); ++i) {
      EXPECT_EQ(runs[0][k][i].track, runs[1][k][i].track);
      EXPECT_EQ(runs[0][k][i].uv, runs[1][k][i].uv);
    }
  }
}

// ---------------------------------------------------------------------------------------
// (f, g) Real EuRoC frames.

// dR_b over [t0, t1] from the gyro (each reading held until the next sample).
SO3 integrateGyro(const std::vector<ImuSample>& imu, Timestamp t0, Timestamp t1, const Vec3& bias) {
  SO3 R;
  auto it = std::upper_bound(imu.begin(), imu.end(), t0,
                             [](Timestamp t, const ImuSample& s) { return t < s.t_ns; });
  if (it != imu.begin()) --it;
  for (; it != imu.end() && it->t_ns < t1; ++it) {
    const Timestamp a = std::max(it->t_ns, t0);
    const Timestamp b = std::next(it) == imu.end() ? t1 : std::min(std::next(it)->t_ns, t1);
    if (b > a) R = R * SO3::exp((it->omega_b - bias) * nsToSeconds(b - a));
  }
  return R;
}

struct RealRun {
  std::vector<double> ms, features, tracked, lost;
  std::size_t frames = 0;
  int states_lost = 0;
  int spanning = 0;  // tracks alive in every frame
};

RealRun runDataset(const Dataset& ds, std::size_t max_frames, bool with_gyro,
                   const std::function<void(const FrameResult&)>& check = nullptr) {
  const std::shared_ptr<const CameraModel> camera = ds.camera->makeModel();
  FeatureTracker tracker(FrontendParams(), camera);
  const Vec3 bias = ds.ground_truth.empty() ? Vec3::Zero() : ds.ground_truth.front().bias.gyro();
  const SO3 R_b_c = ds.camera->T_b_c.rotation();
  RealRun run;
  std::set<std::uint64_t> alive;
  for (std::size_t k = 0; k < std::min(max_frames, ds.images.size()); ++k) {
    const GrayImage img = readGrayImage(ds.images[k].path);
    std::optional<SO3> R;
    if (with_gyro && k > 0) {
      R = cameraRotationFromBody(
          integrateGyro(ds.imu, ds.images[k - 1].t_ns, ds.images[k].t_ns, bias), R_b_c);
    }
    const FrameResult r = tracker.track(ds.images[k].t_ns, img, R);
    if (check) check(r);
    run.ms.push_back(r.ms);
    run.features.push_back(static_cast<double>(r.features.size()));
    if (k > 0) {
      run.tracked.push_back(r.tracked);
      run.lost.push_back(r.lost_klt + r.rejected_fb + r.rejected_ransac);
    }
    run.states_lost += r.ok() ? 0 : 1;
    std::set<std::uint64_t> now;
    for (const Feature& f : r.features) {
      if (k == 0 || alive.count(f.track)) now.insert(f.track);
    }
    alive = std::move(now);
    ++run.frames;
  }
  run.spanning = static_cast<int>(alive.size());
  return run;
}

// (f) The six real frames of the fixture.
TEST(FrontendEuroc, FixtureFramesKeepTheirTracks) {
  const Dataset ds = openDataset(std::string(MVIO_FIXTURES_DIR) + "/euroc_mini");
  ASSERT_TRUE(ds.camera);
  ASSERT_EQ(ds.images.size(), 6u);
  const std::shared_ptr<const CameraModel> camera = ds.camera->makeModel();
  for (const bool with_gyro : {false, true}) {
    double max_xy_error = 0.0;
    const RealRun run = runDataset(ds, 6, with_gyro, [&](const FrameResult& r) {
      EXPECT_GT(r.features.size(), 100u);
      EXPECT_TRUE(r.ok()) << toString(r.state);
      for (const Feature& f : r.features) {
        Vec2 uv;
        camera->project(Vec3(f.xy.x(), f.xy.y(), 1.0), &uv);
        max_xy_error = std::max(max_xy_error, (uv - f.uv).norm());
      }
    });
    std::printf(
        "euroc_mini (%s gyro): features %.0f..%.0f, %d tracks through all 6 frames, "
        "lost per frame mean %.1f\n",
        with_gyro ? "with" : "without", *std::min_element(run.features.begin(), run.features.end()),
        *std::max_element(run.features.begin(), run.features.end()), run.spanning, mean(run.lost));
    EXPECT_GT(run.spanning, 100);
    EXPECT_LT(mean(run.lost), 10.0);
    EXPECT_LT(max_xy_error, 1e-6) << "xy must be the undistortion of uv";
  }
}

// (g) 300 frames of MH_05 (15 s, dark and blurred in places).
TEST(FrontendEuroc, Mh05Sequence) {
  const std::string root = std::string(MVIO_SHARED_DATA_DIR) + "/euroc/MH_05_difficult_dev";
  if (!std::filesystem::exists(root)) {
    GTEST_SKIP() << "shared data absent: " << root << " (the EuRoC excerpt of ../shared/data)";
  }
  const Dataset ds = openDataset(root);
  ASSERT_TRUE(ds.camera);
  for (const bool with_gyro : {true, false}) {
    const RealRun run = runDataset(ds, 300, with_gyro);
    std::printf(
        "MH_05 (%s gyro prior), %zu frames: %.2f ms per frame median (95%% %.2f), features "
        "mean %.1f (min %.0f), tracked from the previous frame mean %.1f, lost+rejected mean "
        "%.1f, %d frames not ok\n",
        with_gyro ? "with" : "without", run.frames, quantile(run.ms, 0.5), quantile(run.ms, 0.95),
        mean(run.features), quantile(run.features, 0.0), mean(run.tracked), mean(run.lost),
        run.states_lost);
    EXPECT_GE(quantile(run.features, 0.5), 60.0);
    EXPECT_GE(quantile(run.tracked, 0.5), 60.0);
    EXPECT_LE(run.states_lost, 3);
  }
}

}  // namespace
}  // namespace mvio::frontend
