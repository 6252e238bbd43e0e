// The whole pipeline on images: a short rendered sequence (always), the static start of
// EuRoC V1_01 and the in-flight start and accuracy on MH_05 (when ../shared/data is there).
#include <filesystem>

#include <gtest/gtest.h>

#include <mvio/eval/trajectory_eval.h>
#include <mvio/experiments/replay.h>
#include <mvio/io/dataset.h>
#include <mvio/io/image_io.h>
#include <mvio/pipeline/config.h>
#include <mvio/pipeline/vio_pipeline.h>
#include <mvio/sim/renderer.h>

#include "testing/temp_dir.h"

namespace mvio {
namespace {

const std::string kData = MVIO_SHARED_DATA_DIR;

double angleDeg(const Vec3& a, const Vec3& b) {
  return std::acos(std::clamp(a.normalized().dot(b.normalized()), -1.0, 1.0)) * 180.0 / M_PI;
}

struct PipelineRun {
  Trajectory online;
  Trajectory smoothed;  ///< the keyframes' final estimates
  std::vector<FrameOutput> frames;
  std::optional<FrameOutput> first_initialized;
};

/// Faults to inject while a dataset is fed: IMU samples dropped in [imu_gap_from, imu_gap_to)
/// and black frames in [black_from, black_to) (seconds after the first frame).
struct Injected {
  double imu_gap_from = -1, imu_gap_to = -1;
  double black_from = -1, black_to = -1;
};

/// Feeds a dataset to the pipeline, frame by frame.
PipelineRun runDataset(const Dataset& d, std::size_t max_frames = 1u << 30,
                       const Injected& inject = {}) {
  const RunConfig config;
  std::shared_ptr<const CameraModel> camera = d.camera->makeModel();
  PipelineParams pp = pipelineParamsFrom(config, camera->focalLength(), d.camera->T_b_c);
  pp.estimator.imu = recordingImuParams(config, d.imu_noise);  // as mvio run does
  VioPipeline vio(pp, camera);
  PipelineRun r;
  std::size_t k = 0;
  for (std::size_t i = 0; i < d.images.size() && i < max_frames; ++i) {
    const auto since = [&](Timestamp t) { return nsToSeconds(t - d.images.front().t_ns); };
    for (; k < d.imu.size() && d.imu[k].t_ns <= d.images[i].t_ns; ++k) {
      const double t = since(d.imu[k].t_ns);
      if (t >= inject.imu_gap_from && t < inject.imu_gap_to) continue;
      vio.addImu(d.imu[k]);
    }
    GrayImage img = readGrayImage(d.images[i].path);
    const double t = since(d.images[i].t_ns);
    if (t >= inject.black_from && t < inject.black_to) {
      std::fill(img.pixels.begin(), img.pixels.end(), std::uint8_t{0});
    }
    FrameOutput f = vio.addFrame(d.images[i].t_ns, img);
    f.tracks.clear();
    if (f.initialized) {
      if (!r.first_initialized) r.first_initialized = f;
      TrajectoryState s;
      s.t_ns = f.t_ns;
      s.T_w_b = f.T_w_b;
      r.online.push_back(s);
    }
    r.frames.push_back(std::move(f));
  }
  for (const KeyframeEstimate& e : vio.keyframes()) {
    TrajectoryState s;
    s.t_ns = e.t_ns;
    s.T_w_b = e.T_w_b;
    r.smoothed.push_back(s);
  }
  return r;
}

TEST(VioPipelineRendered, InitialisesInFlightAndTracksTheTruth) {
  sim::VioScenarioParams sp;
  sp.duration_s = 10.0;
  const sim::VioScenario sc = sim::makeVioScenario(sp);
  auto camera = std::make_shared<PinholeRadtan>(sim::scenarioCamera(sp));
  RunConfig config;
  config.estimator.imu = sp.imu;
  VioPipeline vio(pipelineParamsFrom(config, camera->focalLength(), sc.T_b_c), camera);
  const sim::Scene scene(sim::sceneParamsFor(sp));
  const sim::Renderer renderer(*camera);
  Trajectory est, gt;
  std::size_t k = 0;
  Timestamp init_at = -1;
  for (std::size_t i = 0; i < sc.frames.size(); ++i) {
    const Timestamp t = sc.frames[i].t_ns;
    while (k < sc.imu.samples.size() && sc.imu.samples[k].t_ns <= t)
      vio.addImu(sc.imu.samples[k++]);
    const FrameOutput f =
        vio.addFrame(t, renderer.render(scene, sim::cameraPose(sc, t),
                                        sim::frameNoiseSeed(1, static_cast<std::int64_t>(i))));
    ASSERT_TRUE(f.T_w_b.translation().allFinite());
    EXPECT_GT(f.features, 80) << "frame " << i;
    if (!f.initialized) continue;
    if (init_at < 0) init_at = t;
    TrajectoryState s;
    s.t_ns = t;
    s.T_w_b = f.T_w_b;
    est.push_back(s);
    TrajectoryState g;
    g.t_ns = t;
    g.T_w_b = sc.truth(t).pose();
    gt.push_back(g);
  }
  ASSERT_GE(init_at, 0) << "never initialised";
  EXPECT_LE(nsToSeconds(init_at), 2.5);
  eval::EvalOptions o;
  o.alignment = eval::Alignment::kSe3;
  const eval::EvalResult r = eval::evaluate(est, gt, o);
  // About 12 m after initialisation, dominated by the first seconds after it (measured 1.7%;
  // the 30 s run of mvio run is at 0.46%, docs/benchmarks.md). A regression bound.
  EXPECT_LT(r.ate_m.rmse, 0.03 * r.distance_m) << r.ate_m.rmse << " m over " << r.distance_m;
  // Rotation after the alignment of the 4 unobservable directions (an SE(3) alignment fitted
  // to the positions of a short arc tilts the frame by degrees).
  // Measured 3.1 deg over these 8 s: with the paper's simulated accelerometer (10 times
  // EuRoC's noise) a 2 s window pins roll and pitch only to a few degrees, and the online
  // estimate takes seconds to bring them in (the smoothed keyframes: 0.02 m).
  o.alignment = eval::Alignment::kPosYaw;
  EXPECT_LT(eval::evaluate(est, gt, o).rotation_deg.rmse, 5.0);
}

TEST(VioPipelineReal, FixtureFramesRunWithoutInitialisingTooEarly) {
  const Dataset d = openDataset(std::string(MVIO_FIXTURES_DIR) + "/euroc_mini");
  const PipelineRun r = runDataset(d);
  ASSERT_EQ(r.frames.size(), 6u);
  for (const auto& f : r.frames) {
    EXPECT_GT(f.features, 100);
    EXPECT_FALSE(f.initialized);  // 0.25 s in flight is too short to align
  }
}

TEST(VioPipelineReal, StaticStartOfV1_01GivesGravityAndGyroBias) {
  const std::string root = kData + "/euroc/V1_01_easy_micro";
  if (!std::filesystem::exists(root)) GTEST_SKIP() << root << " is absent (../shared/data)";
  const Dataset d = openDataset(root);
  const PipelineRun r = runDataset(d);
  ASSERT_TRUE(r.first_initialized.has_value()) << "no static start";
  const FrameOutput& f = *r.first_initialized;
  EXPECT_NE(f.event.find("static start"), std::string::npos) << f.event;
  EXPECT_LE(nsToSeconds(f.t_ns - d.images.front().t_ns), 2.5);
  // Ground truth at that time (20 Hz re-estimate: take the nearest row).
  const auto gt = *std::min_element(d.ground_truth.begin(), d.ground_truth.end(),
                                    [&](const TrajectoryState& a, const TrajectoryState& b) {
                                      return std::abs(a.t_ns - f.t_ns) < std::abs(b.t_ns - f.t_ns);
                                    });
  const Vec3 down(0, 0, -1);
  const double tilt = angleDeg(f.T_w_b.rotation().matrix().transpose() * down,
                               gt.T_w_b.rotation().matrix().transpose() * down);
  // The accelerometer bias (about 0.07 m/s^2 here) alone tilts gravity by 0.4 deg.
  EXPECT_LT(tilt, 1.0);
  EXPECT_LT((f.bias.gyro() - gt.bias.gyro()).norm(), 0.002)
      << f.bias.gyro().transpose() << " vs " << gt.bias.gyro().transpose();
}

TEST(VioPipelineReal, Mh05InitialisesInFlightAndStaysNearTheTruth) {
  const std::string root = kData + "/euroc/MH_05_difficult_dev";
  if (!std::filesystem::exists(root)) GTEST_SKIP() << root << " is absent (../shared/data)";
  const Dataset d = openDataset(root);
  const PipelineRun r = runDataset(d);
  ASSERT_TRUE(r.first_initialized.has_value()) << "never initialised";
  EXPECT_LE(nsToSeconds(r.first_initialized->t_ns - d.images.front().t_ns), 2.0);
  EXPECT_NE(r.first_initialized->event.find("visual-inertial"), std::string::npos);
  eval::EvalOptions o;
  o.alignment = eval::Alignment::kSe3;
  const eval::EvalResult e = eval::evaluate(r.online, d.ground_truth, o);
  EXPECT_GE(e.matched, r.online.size() - 1);
  // Issue 6's target: 0.062 m measured with the accelerometer noise of a recording in flight
  // (RunConfig::accel_noise_scale, 8; 0.055 m with 4); 0.120 m with the stated noise and an
  // extra step at every keyframe (docs/benchmarks.md, "The development set").
  EXPECT_LE(e.ate_m.rmse, 0.10) << "over " << e.distance_m << " m";
  // The smoothed keyframes: 0.014 m; a back-end that lost the vision constraints drifts by
  // decimetres.
  const eval::EvalResult es = eval::evaluate(r.smoothed, d.ground_truth, o);
  EXPECT_GE(r.smoothed.size(), 40u);
  EXPECT_LE(es.ate_m.rmse, 0.05) << "over " << es.distance_m << " m";
}

// The replay bed in the default run: the first 20 s of EuRoC V1_02_medium (a fixture: the
// recorded IMU, ground truth and frame times), rendered by `mvio simulate --replay`'s library
// function once for the tests below, and run as `mvio run` runs a recording.
const Dataset& v102Replay() {
  static testing::TempDir dir;
  static const Dataset d = [] {
    const std::string out = (dir.path() / "replay").string();
    const ReplaySummary rs =
        writeReplay(std::string(MVIO_FIXTURES_DIR) + "/euroc_v1_02_20s", out, ReplayOptions());
    EXPECT_EQ(rs.frames, 400u);
    return openDataset(out);
  }();
  return d;
}

int reinitializations(const PipelineRun& r) {
  int n = 0;
  for (const FrameOutput& f : r.frames) {
    if (f.event.rfind("re-initialising", 0) != 0) continue;
    ++n;
    std::printf("%.2f s: %s\n", nsToSeconds(f.t_ns - r.frames.front().t_ns), f.event.c_str());
  }
  return n;
}

double ateOf(const Trajectory& est, const Trajectory& gt) {
  eval::EvalOptions o;
  o.alignment = eval::Alignment::kPosYaw;
  return eval::evaluate(est, gt, o).ate_m.rmse;
}

// It starts at rest on the ground and takes off: a static start within 2 s of the first
// frame, one world frame throughout (no re-initialisation), and the every-frame ATE within
// 0.05 m (0.024 m measured over 15 m).
TEST(VioPipelineReplay, V1_02TakeOffInitialisesAtRestAndTracks) {
  const Dataset& d = v102Replay();
  const PipelineRun r = runDataset(d);
  ASSERT_TRUE(r.first_initialized.has_value()) << "never initialised";
  EXPECT_NE(r.first_initialized->event.find("static start"), std::string::npos)
      << r.first_initialized->event;
  EXPECT_LE(nsToSeconds(r.first_initialized->t_ns - d.images.front().t_ns), 2.0);
  EXPECT_EQ(reinitializations(r), 0);
  eval::EvalOptions o;
  o.alignment = eval::Alignment::kPosYaw;
  const eval::EvalResult e = eval::evaluate(r.online, d.ground_truth, o);
  EXPECT_GE(e.distance_m, 14.0);
  EXPECT_LE(e.ate_m.rmse, 0.05) << "over " << e.distance_m << " m";
  EXPECT_LE(ateOf(r.smoothed, d.ground_truth), 0.05);
}

// In flight, a 0.3 s gap in the IMU (bridged by holding the last reading) and, later, a
// second of black frames (20 frames: a light switched off): neither restarts the estimator;
// the IMU carries it across and the camera is taken up again in the same world frame.
TEST(VioPipelineReplay, AnImuGapAndASecondOfBlackFramesAreBridged) {
  const Dataset& d = v102Replay();
  Injected inject;
  inject.imu_gap_from = 10.0;
  inject.imu_gap_to = 10.3;
  inject.black_from = 14.0;
  inject.black_to = 15.0;
  const PipelineRun r = runDataset(d, 1u << 30, inject);
  ASSERT_TRUE(r.first_initialized.has_value());
  EXPECT_EQ(reinitializations(r), 0);
  const double clean = ateOf(runDataset(d).online, d.ground_truth);
  const double faulty = ateOf(r.online, d.ground_truth);
  std::printf("every-frame ATE %.3f m with the gap and the black frames, %.3f m without\n",
              faulty, clean);
  EXPECT_LE(faulty, 0.1);
  // Tracking resumed after the black frames: the last frames have features and keyframes.
  EXPECT_GE(r.frames.back().features, 100);
}

// Two and a half seconds without a usable image (longer than init.reinit_after_s): the
// pipeline re-initialises, in flight, and continues in the same world frame (from the last
// good estimate propagated by the IMU), so one alignment scores the whole run: its ATE stays
// that of a drift of decimetres (0.094 m measured), where a new world frame would be off by
// metres.
TEST(VioPipelineReplay, ARestartContinuesInTheSameWorldFrame) {
  const Dataset& d = v102Replay();
  Injected inject;
  inject.black_from = 9.0;
  inject.black_to = 11.5;
  const PipelineRun r = runDataset(d, 1u << 30, inject);
  ASSERT_EQ(reinitializations(r), 1);
  std::size_t after = 0;
  for (const TrajectoryState& s : r.online) {
    if (nsToSeconds(s.t_ns - d.images.front().t_ns) > 11.5) ++after;
  }
  EXPECT_GE(after, 100u) << "the second segment";
  eval::EvalOptions o;
  o.alignment = eval::Alignment::kPosYaw;
  const eval::EvalResult e = eval::evaluate(r.online, d.ground_truth, o);
  std::printf("whole-run every-frame ATE across the restart: %.3f m, %.2f deg\n", e.ate_m.rmse,
              e.rotation_deg.rmse);
  EXPECT_LE(e.ate_m.rmse, 0.5);
  // The yaw of the second segment is the first's: a restart that lost it by degrees would
  // show here (one alignment for both segments).
  EXPECT_LE(e.rotation_deg.max, 3.0);
  // The smoothed keyframes of both segments, in time order.
  ASSERT_GE(r.smoothed.size(), 2u);
  for (std::size_t i = 1; i < r.smoothed.size(); ++i) {
    EXPECT_GT(r.smoothed[i].t_ns, r.smoothed[i - 1].t_ns);
  }
  EXPECT_LE(ateOf(r.smoothed, d.ground_truth), 0.5);
}

}  // namespace
}  // namespace mvio
