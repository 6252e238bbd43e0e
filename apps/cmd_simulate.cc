// mvio simulate: write the built-in simulated sequence (the paper's scenario) in the EuRoC
// layout, with the camera observations and the landmarks, and optionally the rendered
// camera images; or, with --replay, a recording's motion with rendered images
// (experiments/replay.h).
#include <chrono>
#include <cstdio>
#include <memory>

#include <fmt/format.h>

#include <mvio/core/assert.h>
#include <mvio/core/error.h>
#include <mvio/experiments/replay.h>
#include <mvio/io/euroc_writer.h>
#include <mvio/io/image_io.h>
#include <mvio/io/output.h>
#include <mvio/sim/renderer.h>
#include <mvio/sim/vio_scenario.h>

#include "commands.h"
#include "progress.h"

namespace mvio::app {
namespace {

struct SimulateOptions {
  std::string out;
  double duration_s = 80.0;
  std::uint64_t seed = 1;
  bool render = false;
  double render_noise = 2.0;
  std::string replay;  ///< a recording folder: replay its motion
  std::string imu = "recorded";
  double blur_ms = 0.0;
  double exposure_variation = 0.0;
  int threads = 0;
};

int runReplay(const SimulateOptions& o) {
  ReplayOptions ro;
  if (o.imu == "recorded") {
    ro.imu = ReplayImu::kRecorded;
  } else if (o.imu == "synthetic") {
    ro.imu = ReplayImu::kSynthetic;
  } else {
    throw InputError("--imu", 0, "", fmt::format("'{}' is not one of recorded, synthetic", o.imu));
  }
  ro.seed = o.seed;
  ro.render_noise = o.render_noise;
  ro.blur_exposure_ms = o.blur_ms;
  ro.exposure_variation = o.exposure_variation;
  ro.threads = o.threads;
  fmt::print("mvio simulate --replay {}: rendering cam0 at the recording's frame times ({} IMU)\n",
             o.replay, toString(ro.imu));
  std::fflush(stdout);
  std::unique_ptr<ProgressBar> bar;
  const ReplaySummary s = writeReplay(o.replay, o.out, ro, [&](std::size_t done, std::size_t n) {
    if (!bar) bar = std::make_unique<ProgressBar>("mvio simulate", static_cast<double>(n), "frames");
    bar->update(static_cast<double>(done));
  });
  if (bar) bar->finish();
  const sim::SceneParams& r = s.room;
  fmt::print(
      "wrote {}: {} frames over {:.1f} s and {:.1f} m ({} outside the ground truth's time span "
      "left out), {} IMU samples ({}), room x [{:.2f}, {:.2f}] y [{:.2f}, {:.2f}] z [{:.2f}, "
      "{:.2f}] m; {:.1f} s ({:.1f} ms per frame)\n",
      o.out, s.frames, s.duration_s, s.distance_m, s.frames_outside, s.imu_samples,
      toString(ro.imu), r.box_min.x(), r.box_max.x(), r.box_min.y(), r.box_max.y(), r.floor_z,
      r.floor_z + r.room_height, s.seconds, 1e3 * s.seconds / static_cast<double>(s.frames));
  return 0;
}

// cam0/data/<t_ns>.png for every camera frame, one at a time, and cam0/data.csv.
void renderImages(const sim::VioScenario& sc, const SimulateOptions& o, const std::string& cam0) {
  const sim::Scene scene(sim::sceneParamsFor(sc.params));
  sim::RenderOptions ro;
  ro.noise_sigma = o.render_noise;
  const sim::Renderer renderer(sim::scenarioCamera(sc.params), ro);
  std::string csv = "#timestamp [ns],filename\n";
  const auto start = std::chrono::steady_clock::now();
  const std::size_t n = sc.frames.size();
  for (std::size_t k = 0; k < n; ++k) {
    const Timestamp t = sc.frames[k].t_ns;
    const std::string name = fmt::format("{}.png", t);
    writeGrayPng(cam0 + "/data/" + name,
                 renderer.render(scene, sim::cameraPose(sc, t),
                                 sim::frameNoiseSeed(o.seed, static_cast<std::int64_t>(k))));
    csv += fmt::format("{},{}\n", t, name);
    if ((k + 1) % 200 == 0 || k + 1 == n) {
      const double s =
          std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
      fmt::print("rendered {}/{} frames ({:.1f} ms per frame)\n", k + 1, n, 1e3 * s / (k + 1));
      std::fflush(stdout);
    }
  }
  writeFileAtomically(cam0 + "/data.csv", csv);
}

int runSimulate(const SimulateOptions& o) {
  if (!o.replay.empty()) return runReplay(o);
  sim::VioScenarioParams sp;
  sp.duration_s = o.duration_s;
  sp.seed = o.seed;
  const sim::VioScenario sc = sim::makeVioScenario(sp);
  const std::string mav = o.out + "/mav0";
  writeEurocImu(mav + "/imu0/data.csv", sc.imu.samples);
  writeImuSensorYaml(mav + "/imu0/sensor.yaml", sp.imu, sp.imu_rate_hz);
  std::vector<GroundTruthState> gt;
  for (std::size_t k = 0; k < sc.imu.samples.size(); ++k) {
    const Timestamp t = sc.imu.samples[k].t_ns;
    const NavState x = sc.truth(t);
    gt.push_back({t, x.pose(), x.velocity(), sc.imu.true_bias[k]});
  }
  writeEurocGroundTruth(mav + "/state_groundtruth_estimate0/data.csv", gt);
  const Mat4 T = [&] {
    Mat4 m = Mat4::Identity();
    m.topLeftCorner<3, 3>() = sc.T_b_c.rotation().matrix();
    m.topRightCorner<3, 1>() = sc.T_b_c.translation();
    return m;
  }();
  std::string cam = fmt::format(
      "%YAML:1.0\nsensor_type: camera\ncomment: mvio simulated pinhole camera\nT_BS:\n  cols: 4\n"
      "  rows: 4\n  data: [");
  for (int i = 0; i < 16; ++i) cam += fmt::format("{}{:.17g}", i ? ", " : "", T(i / 4, i % 4));
  // The camera the observations and the rendered images use.
  const PinholeRadtan camera = sim::scenarioCamera(sp);
  const PinholeRadtan::Intrinsics& K = camera.intrinsics();
  MVIO_ASSERT(K.k1 == 0 && K.k2 == 0 && K.p1 == 0 && K.p2 == 0, "the simulated camera is ideal");
  cam += fmt::format(
      "]\nrate_hz: {}\nresolution: [{}, {}]\ncamera_model: pinhole\nintrinsics: [{}, {}, {}, {}]\n"
      "distortion_model: radial-tangential\ndistortion_coefficients: [0.0, 0.0, 0.0, 0.0]\n"
      "pixel_noise_sigma: {}\n",
      sp.camera_rate_hz, camera.width(), camera.height(), K.fx, K.fy, K.cx, K.cy, sp.pixel_sigma);
  if (o.render) cam += fmt::format("image_noise_sigma: {}\n", o.render_noise);
  writeFileAtomically(mav + "/cam0/sensor.yaml", cam);
  std::string obs = "#timestamp [ns],track,landmark,u [px],v [px]\n";
  std::size_t n = 0;
  for (const auto& f : sc.frames) {
    for (const auto& ob : f.observations) {
      obs += fmt::format("{},{},{},{:.17g},{:.17g}\n", f.t_ns, ob.track, ob.landmark, ob.uv.x(),
                         ob.uv.y());
      ++n;
    }
  }
  writeFileAtomically(mav + "/cam0/observations.csv", obs);
  std::string lm = "#landmark,x [m],y [m],z [m]\n";
  for (std::size_t l = 0; l < sc.landmarks.size(); ++l) {
    lm += fmt::format("{},{:.17g},{:.17g},{:.17g}\n", l, sc.landmarks[l].x(), sc.landmarks[l].y(),
                      sc.landmarks[l].z());
  }
  writeFileAtomically(o.out + "/landmarks.csv", lm);
  if (o.render) renderImages(sc, o, mav + "/cam0");
  fmt::print("wrote {}: {} IMU samples, {} frames, {} observations, {} landmarks ({:.1f} m)\n",
             o.out, sc.imu.samples.size(), sc.frames.size(), n, sc.landmarks.size(),
             sc.distanceTravelled());
  return 0;
}

}  // namespace

void addSimulateCommand(CLI::App& app, int* exit_code) {
  auto o = std::make_shared<SimulateOptions>();
  CLI::App* cmd = app.add_subcommand(
      "simulate",
      "Write the built-in simulated sequence in the EuRoC layout: mav0/imu0 (data.csv, "
      "sensor.yaml), mav0/state_groundtruth_estimate0/data.csv, mav0/cam0/sensor.yaml and "
      "observations.csv (timestamp, track, landmark, u, v), and landmarks.csv; with --render "
      "also the camera images, mav0/cam0/data/<t_ns>.png and data.csv. With --replay SRC: "
      "the motion of the recording SRC (an EuRoC / ASL folder with imu0/data.csv, "
      "state_groundtruth_estimate0/data.csv, cam0/data.csv and cam0/sensor.yaml; its images "
      "need not exist), cam0 rendered at its frame times from the ground truth and T_BS through "
      "its camera model, in a textured box room around the trajectory, with its IMU.");
  cmd->add_option("--out", o->out, "output folder")->required();
  cmd->add_option("--duration", o->duration_s, "simulated duration [s]")
      ->check(CLI::Range(1.0, 3600.0))
      ->capture_default_str();
  cmd->add_option("--seed", o->seed, "random seed")->capture_default_str();
  cmd->add_flag("--render", o->render,
                "also render the camera images of the textured room (752x480, 20 Hz)");
  cmd->add_option("--render-noise", o->render_noise,
                  "Gaussian noise of the rendered images [grey levels]")
      ->check(CLI::Range(0.0, 50.0))
      ->capture_default_str();
  cmd->add_option("--replay", o->replay,
                  "replay this recording's motion (EuRoC / ASL folder) instead of the built-in "
                  "scenario");
  cmd->add_option("--imu", o->imu,
                  "with --replay: recorded (the recording's IMU, byte for byte) or synthetic "
                  "(readings of the ground truth with the noise of imu0/sensor.yaml)")
      ->capture_default_str();
  cmd->add_option("--blur", o->blur_ms,
                  "with --replay: motion blur over this exposure time [ms] (0: none)")
      ->check(CLI::Range(0.0, 100.0))
      ->capture_default_str();
  cmd->add_option("--exposure-variation", o->exposure_variation,
                  "with --replay: grey levels scaled by 1 + A sin(2 pi t / 8 s) (0: none)")
      ->check(CLI::Range(0.0, 0.9))
      ->capture_default_str();
  cmd->add_option("--threads", o->threads, "with --replay: rendering threads (0: one per core)")
      ->check(CLI::Range(0, 64))
      ->capture_default_str();
  cmd->callback([o, exit_code] { *exit_code = runSimulate(*o); });
}

}  // namespace mvio::app
