// mvio run: the main job. Without a dataset it runs the estimator on the built-in simulated
// sequence (the paper's scenario, Knowl 10: a 3D circle of about 120 m, IMU at 200 Hz with
// the paper's noise and bias walks, a 752x480 camera at 20 Hz with 1-pixel noise, known data
// association) and scores it against the simulated truth.
//
// SIGINT and SIGTERM stop a run cleanly: the processing loops stop before the next frame, the
// outputs are written for what was processed (metrics.json says "interrupted": true), and the
// exit code is 128 + the signal (130, 143), as a shell reports a process killed by it.
#include <signal.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <fstream>
#include <functional>
#include <iostream>
#include <unordered_map>

#include <unistd.h>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include <mvio/core/error.h>
#include <mvio/io/dataset.h>
#include <mvio/io/image_io.h>
#include <mvio/pipeline/config.h>
#include <mvio/pipeline/sim_runner.h>
#include <mvio/pipeline/vio_pipeline.h>
#include <mvio/sim/renderer.h>

#include "commands.h"
#include "progress.h"
#include "run_output.h"

namespace mvio::app {
namespace {

// ---- Stopping on SIGINT / SIGTERM.
// The handler only stores into lock-free atomics (async-signal-safe); the processing loops read
// g_stop before each frame (or keyframe). It stays installed until the outputs are written, so
// a second Ctrl-C while they are written is noted and otherwise ignored: it cannot leave a set
// of files from two different moments. (Each file is written to a temporary name and renamed,
// so even SIGKILL leaves no partial file.)
std::atomic<bool> g_stop{false};
std::atomic<int> g_stop_signal{0};  ///< the first signal received, 0 for none
bool g_said_interrupted = false;    ///< sayInterrupted() ran (not touched by the handler)
static_assert(std::atomic<bool>::is_always_lock_free && std::atomic<int>::is_always_lock_free,
              "the signal handler may only touch lock-free atomics");

void onStopSignal(int sig) {
  int none = 0;
  g_stop_signal.compare_exchange_strong(none, sig);
  g_stop.store(true);
}

/// Handles SIGINT and SIGTERM with onStopSignal for its lifetime (the run command's), then
/// restores the previous handlers. A signal that was ignored when mvio started (e.g. SIGINT of
/// a background job of a non-interactive shell) stays ignored.
class StopOnSignals {
 public:
  StopOnSignals() {
    g_stop = false;
    g_stop_signal = 0;
    g_said_interrupted = false;
    struct sigaction sa {};
    sa.sa_handler = onStopSignal;
    sigemptyset(&sa.sa_mask);
    sa.sa_flags = SA_RESTART;  // file reads and writes in progress carry on: the loops poll
    install(SIGINT, sa, &old_int_);
    install(SIGTERM, sa, &old_term_);
  }
  ~StopOnSignals() {
    sigaction(SIGINT, &old_int_, nullptr);
    sigaction(SIGTERM, &old_term_, nullptr);
  }
  StopOnSignals(const StopOnSignals&) = delete;
  StopOnSignals& operator=(const StopOnSignals&) = delete;

 private:
  static void install(int sig, const struct sigaction& sa, struct sigaction* old) {
    sigaction(sig, nullptr, old);
    if (old->sa_handler != SIG_IGN) sigaction(sig, &sa, nullptr);
  }
  struct sigaction old_int_ {};
  struct sigaction old_term_ {};
};

const char* signalName(int sig) {
  switch (sig) {
    case SIGINT:
      return "SIGINT";
    case SIGTERM:
      return "SIGTERM";
    default:
      return "a signal";
  }
}

/// Says on stderr where an interrupted run stopped and what its outputs hold. `t_s`: seconds of
/// data processed; `count` frames (or keyframes, `unit`); `wrote`: the outputs were written.
void sayInterrupted(double t_s, std::size_t count, const char* unit, const std::string& out,
                    bool wrote) {
  const std::string what =
      !wrote ? "the estimator had not initialised, so there is no trajectory to write"
             : (out.empty() ? "the summary covers what was processed"
                            : fmt::format("the outputs in {} cover what was processed", out));
  g_said_interrupted = true;
  fmt::print(stderr, "mvio run: interrupted by {} at t = {:.1f} s after {} {}; {}\n",
             signalName(g_stop_signal.load()), t_s, count, unit, what);
}

struct RunOptions {
  std::string dataset;
  double duration_s = 0.0;  ///< 0: 30 s rendered, 80 s with known association
  std::uint64_t seed = 1;
  int landmarks = 600;
  bool quiet = false;
  std::string config_path;
  bool print_config = false;
  std::string out;
  std::string align = "se3";
  bool known_association = false;
};


/// The process's resident memory [MB] (Linux /proc/self/statm), or NaN where unavailable.
double residentMb() {
  std::ifstream statm("/proc/self/statm");
  long pages_total = 0, pages_resident = 0;
  if (!(statm >> pages_total >> pages_resident)) return NAN;
  return static_cast<double>(pages_resident) * static_cast<double>(sysconf(_SC_PAGESIZE)) /
         (1024.0 * 1024.0);
}

TrajectoryState toState(const KeyframeEstimate& e) {
  TrajectoryState s;
  s.t_ns = e.t_ns;
  s.T_w_b = e.T_w_b;
  s.has_velocity_bias = true;
  s.v_w = e.v_w;
  s.bias = e.bias;
  s.pose_covariance = e.pose_covariance;
  return s;
}

int runSimulatedVio(const RunOptions& o) {
  const eval::Alignment alignment = [&] {
    const auto a = eval::parseAlignment(o.align);
    if (!a)
      throw InputError("--align", 0, "",
                       fmt::format("'{}' is not one of se3, sim3, posyaw, none", o.align));
    return *a;
  }();
  RunConfig config;
  if (!o.config_path.empty()) config = loadRunConfig(o.config_path);
  sim::VioScenarioParams sp;
  sp.duration_s = o.duration_s > 0 ? o.duration_s : 80.0;
  sp.seed = o.seed;
  sp.num_landmarks = o.landmarks;
  if (!config.use_dataset_imu_noise) sp.imu = config.estimator.imu;
  const sim::VioScenario sc = sim::makeVioScenario(sp);
  // The simulated sensors play the part of a dataset's calibration: the IMU noise (unless
  // imu.use_dataset_noise is false), the extrinsic, the camera and the pixel noise.
  EstimatorParams ep = estimatorParamsFrom(config, sp.focal);
  ep.T_b_c = sc.T_b_c;
  if (config.use_dataset_imu_noise) {
    ep.imu = sp.imu;
    config.estimator.imu = sp.imu;
  }
  if (o.print_config) {
    fmt::print("{}", formatRunConfig(config));
    return 0;
  }
  fmt::print(
      "mvio run: built-in simulated sequence ({:.0f} s, {:.1f} m, {} landmarks, IMU {:.0f} Hz, "
      "camera {:.0f} Hz, keyframes every {} frames, seed {})\n",
      sp.duration_s, sc.distanceTravelled(), sp.num_landmarks, sp.imu_rate_hz, sp.camera_rate_hz,
      config.keyframe_every_frames, sp.seed);
  std::fflush(stdout);  // a log or a supervising process sees at once that the run started
  if (!o.quiet) {
    fmt::print("{:>8} {:>12} {:>13} {:>9} {:>12} {:>9}\n", "t [s]", "pos err [m]", "rot err [deg]",
               "NEES (6)", "backend [ms]", "factors");
  }
  int shown = 0;
  ProgressBar bar("mvio run", sp.duration_s, "s");
  // Resident memory while the estimator runs (the scenario is already in memory), every
  // 60 s of data: its growth is the estimator's.
  std::vector<std::pair<double, double>> memory{{0.0, residentMb()}};
  const SimRunResult r = runSimulatedSequence(
      sc, ep, config.keyframe_every_frames,
      [&](const KeyframeEstimate& e) {
        bar.update(nsToSeconds(e.t_ns));
        if (nsToSeconds(e.t_ns) >= memory.back().first + 60.0) {
          memory.emplace_back(nsToSeconds(e.t_ns), residentMb());
        }
        if (o.quiet || ++shown % 10 != 0) return;
        const KeyframeError err = scoreKeyframe(e, sc);
        bar.finish();
        fmt::print("{:8.1f} {:12.3f} {:13.3f} {:9.2f} {:12.2f} {:9d}\n", nsToSeconds(e.t_ns),
                   err.position_m, err.rotation_deg, err.nees, e.update_ms, e.vision_factors);
        std::fflush(stdout);
      },
      /*sample_prior=*/true, &g_stop);
  bar.finish();

  RunRecord rec;
  rec.title = "mvio run: built-in simulated sequence";
  rec.source = fmt::format("simulated (seed {}, {:.0f} s, {} landmarks)", sp.seed, sp.duration_s,
                           sp.num_landmarks);
  for (const auto& e : r.online) rec.online.push_back(toState(e));
  for (const auto& e : r.smoothed) rec.smoothed.push_back(toState(e));
  rec.ground_truth = scenarioGroundTruth(sc);
  for (const auto& e : r.online) rec.timing.push_back({e.t_ns, std::nullopt, e.update_ms});
  rec.timing.front().backend_ms.reset();  // the first keyframe is the prior, not an update
  rec.start_ns = sc.frames.front().t_ns;
  rec.processed_until_ns = r.online.back().t_ns;
  rec.interrupted = r.stopped;
  rec.data_duration_s =
      r.stopped ? nsToSeconds(rec.processed_until_ns - rec.start_ns) : sp.duration_s;
  rec.wall_s = r.wall_s;
  rec.config_yaml = formatRunConfig(config);
  rec.anchored_in_ground_truth_frame = true;
  rec.extra["frontend"] = "known data association (simulated observations)";
  rec.extra["backend_ms_p99"] = r.backend_ms_p99;
  rec.extra["resident_mb"] = nlohmann::json::array();
  for (const auto& [t, mb] : memory) rec.extra["resident_mb"].push_back({{"t_s", t}, {"mb", mb}});
  rec.extra["backend_ms_first_quarter"] = r.backend_ms_first_quarter;
  rec.extra["backend_ms_last_quarter"] = r.backend_ms_last_quarter;
  rec.extra["simulation"] = {{"position_rmse_m", r.online_position_rmse_m},
                             {"smoothed_position_rmse_m", r.smoothed_position_rmse_m},
                             {"rotation_rmse_deg", r.online_rotation_rmse_deg},
                             {"mean_nees", r.mean_nees},
                             {"note", "against the simulated truth without alignment"}};
  const RunSummary s = finishRun(rec, alignment, o.out);

  // An interrupted run covers part of the scenario's distance: the evaluation's says how much.
  fmt::print("\n{} keyframes over {:.1f} m\n", r.online.size(),
             r.stopped && s.online ? s.online->distance_m : r.distance_m);
  fmt::print("online position RMSE   {:.3f} m, rotation RMSE {:.3f} deg (no alignment)\n",
             r.online_position_rmse_m, r.online_rotation_rmse_deg);
  fmt::print("smoothed position RMSE {:.3f} m, rotation RMSE {:.3f} deg (no alignment)\n",
             r.smoothed_position_rmse_m, r.smoothed_rotation_rmse_deg);
  if (s.online) {
    fmt::print("ATE RMSE after {} alignment: online {:.3f} m, smoothed {:.3f} m\n",
               eval::alignmentName(alignment), s.online->ate_m.rmse,
               s.smoothed ? s.smoothed->ate_m.rmse : NAN);
  }
  fmt::print("mean pose NEES {:.2f} (6 for a consistent estimator)\n", r.mean_nees);
  fmt::print(
      "back-end per keyframe: median {:.2f} ms, 99th percentile {:.2f} ms; median over the "
      "first / last quarter {:.2f} / {:.2f} ms\n",
      r.backend_ms_median, r.backend_ms_p99, r.backend_ms_first_quarter, r.backend_ms_last_quarter);
  fmt::print("whole run {:.2f} s for {:.1f} s of data ({:.0f}x real time)\n", r.wall_s,
             rec.data_duration_s, rec.data_duration_s / std::max(r.wall_s, 1e-9));
  if (memory.size() >= 2 && std::isfinite(memory.front().second)) {
    const auto& [t1, m1] = memory.back();
    const auto& [t0, m0] = memory[1];  // after the first minute: the start-up is done
    fmt::print(
        "resident memory: {:.0f} MB when the estimator started, {:.0f} MB at {:.0f} s{}\n",
        memory.front().second, m1, t1,
        memory.size() >= 3 ? fmt::format("; growth {:.1f} MB per minute of data after the first",
                                         (m1 - m0) / std::max((t1 - t0) / 60.0, 1e-9))
                           : "");
  }
  if (!o.out.empty()) {
    fmt::print(
        "wrote {}: trajectory.tum, states.csv, trajectory_smoothed.tum, states_smoothed.csv, "
        "{}config.yaml\n",
        o.out, s.online ? "groundtruth.csv, metrics.json, report.html, " : "");
  }
  std::fflush(stdout);  // before the message on stderr, so that a terminal shows it last
  if (r.stopped) {
    sayInterrupted(rec.data_duration_s, r.online.size(), "keyframes", o.out, /*wrote=*/true);
  }
  return 0;
}

eval::Alignment parseAlign(const std::string& a) {
  const auto al = eval::parseAlignment(a);
  if (!al)
    throw InputError("--align", 0, "",
                     fmt::format("'{}' is not one of se3, sim3, posyaw, none", a));
  return *al;
}

/// Feeds the IMU and the frames to the pipeline and records the run: the state of every frame
/// after initialisation, the timing of every frame, the smoothed keyframes. Stops before the
/// next frame once g_stop is set (rec->interrupted), and then records the frames processed.
void processFrames(VioPipeline& vio, const std::vector<ImuSample>& imu,
                   const std::vector<Timestamp>& times,
                   const std::function<GrayImage(std::size_t)>& image, bool quiet, RunRecord* rec,
                   const std::function<void(const FrameOutput&)>& on_frame = {},
                   bool count_image_time = true) {
  const auto start = std::chrono::steady_clock::now();
  double image_s = 0.0;  // producing the images (reading files, or rendering)
  ProgressBar bar("mvio run", nsToSeconds(times.back() - times.front()), "s");
  std::size_t k = 0;
  std::size_t i = 0;  // after the loop: the number of frames processed
  for (; i < times.size() && !g_stop.load(); ++i) {
    while (k < imu.size() && imu[k].t_ns <= times[i]) vio.addImu(imu[k++]);
    const auto t_image = std::chrono::steady_clock::now();
    const GrayImage img = image(i);
    image_s += std::chrono::duration<double>(std::chrono::steady_clock::now() - t_image).count();
    const FrameOutput f = vio.addFrame(times[i], img);
    bar.update(nsToSeconds(times[i] - times.front()));
    rec->timing.push_back(
        {f.t_ns, f.frontend_ms,
         f.keyframe || f.backend_ms > 0 ? std::optional(f.backend_ms) : std::nullopt});
    if (!f.event.empty() &&
        (!quiet || f.event.rfind("initialised", 0) == 0 || f.event.rfind("re-init", 0) == 0)) {
      bar.finish();
      fmt::print("{:.3f} s: {}\n", nsToSeconds(times[i] - times.front()), f.event);
      std::fflush(stdout);  // e.g. "initialised" reaches a log at once
    }
    if (on_frame) on_frame(f);
    if (!f.initialized) continue;
    TrajectoryState s;
    s.t_ns = f.t_ns;
    s.T_w_b = f.T_w_b;
    s.has_velocity_bias = true;
    s.v_w = f.v_w;
    s.bias = f.bias;
    rec->online.push_back(s);
  }
  bar.finish();
  const std::size_t frames = i;
  rec->interrupted = frames < times.size();
  rec->start_ns = times.front();
  rec->processed_until_ns = frames > 0 ? times[frames - 1] : times.front();
  rec->wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  rec->extra["image_source_s"] = image_s;
  if (!count_image_time) {
    rec->wall_s -= image_s;
    rec->extra["wall_s_note"] = "without the time spent rendering the images";
  }
  rec->data_duration_s = nsToSeconds(rec->processed_until_ns - rec->start_ns);
  for (const auto& e : vio.keyframes()) rec->smoothed.push_back(toState(e));
  rec->extra["reinitializations"] = vio.reinitializations();
  // A re-initialisation continues in the same world frame: the run is one trajectory of
  // this many segments, scored as a whole.
  rec->extra["segments"] = vio.reinitializations() + 1;
  rec->extra["frames"] = frames;
  if (rec->interrupted) rec->extra["frames_in_sequence"] = times.size();
  rec->extra["frames_initialized"] = rec->online.size();
  if (!rec->online.empty()) {
    rec->extra["initialized_after_s"] = nsToSeconds(rec->online.front().t_ns - times.front());
  }
}

/// The summary of a run on images (and, for an interrupted one, the message on stderr); 3 if
/// it never initialised.
int printImageRunSummary(const RunRecord& rec, const RunSummary& s, eval::Alignment alignment,
                         int reinits, const std::string& out) {
  const std::size_t frames = rec.extra.at("frames").get<std::size_t>();
  if (rec.online.size() < 2) {
    fmt::print("not initialised: no trajectory\n");
    std::fflush(stdout);
    if (rec.interrupted) sayInterrupted(rec.data_duration_s, frames, "frames", out, false);
    return 3;
  }
  fmt::print(
      "\ninitialised after {:.2f} s; {} of {} frames estimated; {} keyframes; {} "
      "re-initialisations\n",
      rec.extra.at("initialized_after_s").get<double>(), rec.online.size(), frames,
      rec.smoothed.size(), reinits);
  if (s.online) {
    fmt::print(
        "ATE RMSE ({}): every frame {:.3f} m ({}), smoothed keyframes {:.3f} m\n",
        eval::alignmentName(alignment), s.online->ate_m.rmse,
        percentOfDistance(s.online->ate_m.rmse, s.online->distance_m),
        s.smoothed ? s.smoothed->ate_m.rmse : NAN);
  }
  const auto& m = s.metrics;
  fmt::print("front-end median {:.2f} ms per frame; back-end median {:.2f} ms per keyframe\n",
             m["frontend_ms_median"].is_null() ? 0.0 : m["frontend_ms_median"].get<double>(),
             m["backend_ms_median"].is_null() ? 0.0 : m["backend_ms_median"].get<double>());
  fmt::print("whole run {:.2f} s for {:.1f} s of data ({:.1f}x real time){}\n", rec.wall_s,
             rec.data_duration_s, rec.data_duration_s / std::max(rec.wall_s, 1e-9),
             rec.extra.contains("wall_s_note") ? " without rendering the images" : "");
  if (!out.empty()) fmt::print("wrote {}\n", out);
  std::fflush(stdout);  // before the message on stderr, so that a terminal shows it last
  if (rec.interrupted) sayInterrupted(rec.data_duration_s, frames, "frames", out, true);
  return 0;
}

int runDataset(const RunOptions& o) {
  const eval::Alignment alignment = parseAlign(o.align);
  RunConfig config;
  if (!o.config_path.empty()) config = loadRunConfig(o.config_path);
  const Dataset d = openDataset(o.dataset, config.dataset);
  if (!d.camera || d.images.empty()) {
    throw InputError(o.dataset, 0, "", "the dataset has no camera images (cam0/data.csv)");
  }
  // The stated noise goes into --print-config and config.yaml; the estimator's copy has the
  // accelerometer scales applied.
  config.estimator.imu = statedImuParams(config, d.imu_noise);
  std::shared_ptr<const CameraModel> camera = d.camera->makeModel();
  PipelineParams pp = pipelineParamsFrom(config, camera->focalLength(), d.camera->T_b_c);
  pp.estimator.imu = recordingImuParams(config, d.imu_noise);
  if (o.print_config) {
    fmt::print("{}", formatRunConfig(config));
    return 0;
  }
  fmt::print("mvio run: {} ({} format): {} IMU samples, {} frames {}x{} ({}), {:.1f} s{}\n",
             o.dataset, d.format, d.imu.size(), d.images.size(), d.camera->width, d.camera->height,
             camera->name(), d.durationSeconds(),
             d.ground_truth.empty() ? ", no ground truth" : ", with ground truth");
  {
    const ImuParams& used = pp.estimator.imu;
    fmt::print(
        "IMU noise ({}): gyroscope {:g} rad/s/sqrt(Hz), walk {:g}; accelerometer {:g} "
        "m/s^2/sqrt(Hz) ({:g} x stated), walk {:g} ({:g} x stated)\n",
        config.use_dataset_imu_noise && d.imu_noise ? "the dataset's" : "the configuration's",
        used.gyro_noise_density, used.gyro_random_walk, used.accel_noise_density,
        config.accel_noise_scale, used.accel_random_walk, config.accel_random_walk_scale);
  }
  std::fflush(stdout);
  for (const ImuGap& g : d.imu_gaps) {
    fmt::print("warning: {}:{}: IMU gap of {:.3f} s bridged\n", d.imu_path, g.line, g.seconds());
  }
  VioPipeline vio(pp, camera);
  RunRecord rec;
  rec.title = fmt::format("mvio run: {}", o.dataset);
  rec.source = o.dataset;
  std::vector<Timestamp> times;
  for (const auto& img : d.images) times.push_back(img.t_ns);
  processFrames(
      vio, d.imu, times,
      [&](std::size_t i) {
        GrayImage img = readGrayImage(d.images[i].path);
        if (img.width != d.camera->width || img.height != d.camera->height) {
          throw InputError(
              d.images[i].path, 0, "",
              fmt::format("the image is {}x{}; the calibration ({}) says {}x{}", img.width,
                          img.height, d.camera->source, d.camera->width, d.camera->height));
        }
        return img;
      },
      o.quiet, &rec);
  if (rec.online.size() < 2)
    return printImageRunSummary(rec, {}, alignment, vio.reinitializations(), o.out);
  rec.ground_truth = d.ground_truth;
  rec.config_yaml = formatRunConfig(config);
  const RunSummary s = finishRun(rec, alignment, o.out);
  return printImageRunSummary(rec, s, alignment, vio.reinitializations(), o.out);
}

/// The rendered synthetic sequence: the paper's scenario seen by a camera in a textured
/// room, through the whole pipeline (front-end, initialisation in flight, estimator).
int runRendered(const RunOptions& o) {
  const eval::Alignment alignment = parseAlign(o.align);
  RunConfig config;
  if (!o.config_path.empty()) config = loadRunConfig(o.config_path);
  sim::VioScenarioParams sp;
  sp.duration_s = o.duration_s > 0 ? o.duration_s : 30.0;
  sp.seed = o.seed;
  if (!config.use_dataset_imu_noise) sp.imu = config.estimator.imu;
  config.estimator.imu = sp.imu;
  const sim::VioScenario sc = sim::makeVioScenario(sp);
  auto camera = std::make_shared<PinholeRadtan>(sim::scenarioCamera(sp));
  const PipelineParams pp = pipelineParamsFrom(config, camera->focalLength(), sc.T_b_c);
  if (o.print_config) {
    fmt::print("{}", formatRunConfig(config));
    return 0;
  }
  const sim::Scene scene(sim::sceneParamsFor(sp));
  sim::RenderOptions ro;
  const sim::Renderer renderer(*camera, ro);
  fmt::print(
      "mvio run: rendered synthetic sequence ({:.0f} s, {:.1f} m, 752x480 at {:.0f} Hz rendered "
      "in a textured room, IMU {:.0f} Hz with the paper's noise, seed {})\n",
      sp.duration_s, sc.distanceTravelled(), sp.camera_rate_hz, sp.imu_rate_hz, sp.seed);
  std::fflush(stdout);
  VioPipeline vio(pp, camera);
  RunRecord rec;
  rec.title = "mvio run: rendered synthetic sequence";
  rec.source = fmt::format("rendered (seed {}, {:.0f} s)", sp.seed, sp.duration_s);
  std::vector<Timestamp> times;
  for (const auto& f : sc.frames) times.push_back(f.t_ns);
  // Tracking accuracy: each track's first pixel back-projected onto the known scene and
  // projected into the later frames, against where the front-end put it.
  std::unordered_map<std::uint64_t, Vec3> first_point;
  std::vector<double> track_err;
  std::size_t frame = 0;
  processFrames(
      vio, sc.imu.samples, times,
      [&](std::size_t i) {
        return renderer.render(scene, sim::cameraPose(sc, times[i]),
                               sim::frameNoiseSeed(sp.seed, static_cast<std::int64_t>(i)));
      },
      o.quiet, &rec,
      [&](const FrameOutput& f) {
        const Pose3 T_w_c = sim::cameraPose(sc, times[frame++]);
        for (const auto& ft : f.tracks) {
          if (ft.age == 0) {
            Vec3 bearing;
            if (camera->unproject(ft.uv, &bearing) != ProjectionStatus::kOk) continue;
            const auto hit = scene.intersect(T_w_c.translation(), T_w_c.rotation() * bearing);
            if (hit) first_point[ft.track] = hit->point;
            continue;
          }
          const auto it = first_point.find(ft.track);
          if (it == first_point.end()) continue;
          Vec2 uv;
          const Vec3 p_c = T_w_c.inverse().rotation() * it->second + T_w_c.inverse().translation();
          if (camera->project(p_c, &uv) == ProjectionStatus::kBehindCamera) continue;
          track_err.push_back((uv - ft.uv).norm());
        }
      },
      /*count_image_time=*/false);
  rec.ground_truth = scenarioGroundTruth(sc);
  if (!track_err.empty()) {
    std::sort(track_err.begin(), track_err.end());
    const double med = track_err[track_err.size() / 2];
    const double p95 =
        track_err[static_cast<std::size_t>(0.95 * static_cast<double>(track_err.size() - 1))];
    rec.extra["tracking_error_px"] = {{"median", med}, {"p95", p95}, {"count", track_err.size()}};
    fmt::print(
        "tracked points against the true projections: median {:.3f} px, 95% {:.3f} px ({} "
        "measurements)\n",
        med, p95, track_err.size());
  }
  if (rec.online.size() < 2)
    return printImageRunSummary(rec, {}, alignment, vio.reinitializations(), o.out);
  rec.config_yaml = formatRunConfig(config);
  const RunSummary s = finishRun(rec, alignment, o.out);
  return printImageRunSummary(rec, s, alignment, vio.reinitializations(), o.out);
}

}  // namespace

void addRunCommand(CLI::App& app, int* exit_code) {
  auto o = std::make_shared<RunOptions>();
  CLI::App* cmd = app.add_subcommand(
      "run",
      "Run visual-inertial odometry on a recording (EuRoC / ASL or TUM-VI folder) or, without "
      "one, on the built-in rendered synthetic sequence (the paper's scenario seen by a "
      "camera in a textured room), scored against the ground truth.");
  cmd->add_option("--duration", o->duration_s,
                  "simulated duration [s] (default 30 rendered, 80 with --known-association)")
      ->check(CLI::Range(2.0, 3600.0));
  cmd->add_option("--landmarks", o->landmarks, "number of landmarks")
      ->check(CLI::Range(10, 100000))
      ->capture_default_str();
  cmd->add_option("--seed", o->seed, "random seed")->capture_default_str();
  cmd->add_option("--config", o->config_path,
                  "YAML configuration file (see --print-config for every key, its unit and "
                  "default)");
  cmd->add_flag("--print-config", o->print_config,
                "print the configuration in force (a valid configuration file) and exit");
  cmd->add_option("--out", o->out,
                  "output folder: trajectories (TUM, full-state CSV), config.yaml, "
                  "groundtruth.csv, metrics.json, report.html");
  cmd->add_option("--align", o->align, "alignment for metrics: se3, sim3, posyaw, none")
      ->capture_default_str();
  cmd->add_flag("--quiet", o->quiet, "print only the summary");
  cmd->add_flag("--known-association", o->known_association,
                "the simulated sequence without images: the estimator on the simulated feature "
                "observations (the paper's scenario, 80 s by default)");
  cmd->add_option("dataset", o->dataset,
                  "EuRoC / ASL or TUM-VI folder (mav0/imu0, cam0, ...); without it the built-in "
                  "simulated sequence");
  cmd->callback([o, exit_code] {
    const StopOnSignals stop_on_signals;
    if (!o->dataset.empty()) {
      *exit_code = runDataset(*o);
    } else if (o->known_association) {
      *exit_code = runSimulatedVio(*o);
    } else {
      *exit_code = runRendered(*o);
    }
    // Whether the signal cut the run short (the run said so) or came while the outputs were
    // written (they were finished), the exit code tells the caller that it arrived.
    if (const int sig = g_stop_signal.load()) {
      if (!g_said_interrupted) {
        fmt::print(stderr,
                   "mvio run: {} arrived after the last frame; the run and its outputs are "
                   "complete\n",
                   signalName(sig));
      }
      *exit_code = 128 + sig;
    }
  });
}

}  // namespace mvio::app
