#include <mvio/experiments/faults.h>

#include <algorithm>
#include <chrono>
#include <cmath>

#include <fmt/format.h>

#include <mvio/core/assert.h>
#include <mvio/core/error.h>
#include <mvio/eval/trajectory_eval.h>
#include <mvio/pipeline/sim_runner.h>
#include <mvio/sim/renderer.h>

namespace mvio {
namespace {

bool finiteOutput(const FrameOutput& f) {
  if (!f.T_w_b.rotation().matrix().allFinite() || !f.T_w_b.translation().allFinite()) return false;
  if (!f.v_w.allFinite() || !f.bias.vector().allFinite()) return false;
  return !f.pose_covariance || f.pose_covariance->allFinite();
}

Timestamp at(double duration_s, double fraction) { return secondsToNs(duration_s * fraction); }

void eraseImu(SensorStreams& s, const std::function<bool(std::size_t, const ImuSample&)>& drop) {
  std::vector<ImuSample> kept;
  for (std::size_t k = 0; k < s.imu.size(); ++k) {
    if (!drop(k, s.imu[k])) kept.push_back(s.imu[k]);
  }
  s.imu = std::move(kept);
}

void eraseFrames(SensorStreams& s, const std::function<bool(std::size_t, Timestamp)>& drop) {
  SensorStreams out;
  out.imu = std::move(s.imu);
  for (std::size_t k = 0; k < s.t_ns.size(); ++k) {
    if (drop(k, s.render_t_ns[k])) continue;
    out.t_ns.push_back(s.t_ns[k]);
    out.render_t_ns.push_back(s.render_t_ns[k]);
    out.edit.push_back(s.edit[k]);
  }
  s = std::move(out);
}

void editFrames(SensorStreams& s, Timestamp from, Timestamp to, SensorStreams::ImageEdit e) {
  for (std::size_t k = 0; k < s.t_ns.size(); ++k) {
    if (s.render_t_ns[k] >= from && s.render_t_ns[k] < to) s.edit[k] = e;
  }
}

}  // namespace

FaultRunParams defaultFaultRunParams(double duration_s) {
  FaultRunParams p;
  p.scenario.duration_s = duration_s;
  return p;
}

std::vector<FaultCase> standardFaultCases(double T) {
  using Edit = SensorStreams::ImageEdit;
  std::vector<FaultCase> c;
  c.push_back({"none", "no fault (the reference)", "runs, initialises once", nullptr, 0.5, 0, "", true, 0.0, 0});
  c.push_back({"imu_drop_single", "every 37th IMU sample dropped (single missing samples)",
               "keeps running; the held reading bridges each 10 ms hole",
               [](SensorStreams& s) { eraseImu(s, [](std::size_t k, auto&) { return k % 37 == 36; }); },
               0.5, 0, "", true, 0.0, 0});
  c.push_back({"imu_gap_0.5s", fmt::format("no IMU for 0.5 s from {:.1f} s", 0.5 * T),
               "keeps running (the gap is bridged by the last reading) or re-initialises; no NaN",
               [T](SensorStreams& s) {
                 const Timestamp a = at(T, 0.5), b = a + secondsToNs(0.5);
                 eraseImu(s, [&](std::size_t, const ImuSample& x) { return x.t_ns > a && x.t_ns < b; });
               },
               1.0, 0, "", true, 0.0, 1});
  c.push_back({"frames_dropped",
               fmt::format("every 5th frame dropped, and all frames for 1 s from {:.1f} s", 0.55 * T),
               "keeps running on the IMU through the hole",
               [T](SensorStreams& s) {
                 const Timestamp a = at(T, 0.55), b = a + secondsToNs(1.0);
                 eraseFrames(s, [&](std::size_t k, Timestamp t) { return k % 5 == 4 || (t >= a && t < b); });
               },
               0.5, 0, "", true, 0.0, 0});
  c.push_back({"imu_duplicate_timestamps", "every 100th IMU sample sent twice",
               "the repeats are refused and counted; the run is unaffected",
               [](SensorStreams& s) {
                 std::vector<ImuSample> out;
                 for (std::size_t k = 0; k < s.imu.size(); ++k) {
                   out.push_back(s.imu[k]);
                   if (k % 100 == 99) out.push_back(s.imu[k]);
                 }
                 s.imu = std::move(out);
               },
               0.5, 10, "", true, 0.0, 0});
  c.push_back({"imu_out_of_order", "pairs of IMU samples swapped every 250 samples",
               "the late sample of each pair is refused and counted",
               [](SensorStreams& s) {
                 for (std::size_t k = 249; k + 1 < s.imu.size(); k += 250) std::swap(s.imu[k], s.imu[k + 1]);
               },
               0.5, 5, "", true, 0.0, 0});
  c.push_back({"frames_out_of_order",
               fmt::format("two frames swapped at {:.1f} s and one frame sent twice at {:.1f} s",
                           0.3 * T, 0.6 * T),
               "the late and repeated frames are refused and counted",
               [T](SensorStreams& s) {
                 const auto idx = [&](double f) {
                   const auto i = static_cast<std::size_t>(
                       std::lower_bound(s.render_t_ns.begin(), s.render_t_ns.end(), at(T, f)) -
                       s.render_t_ns.begin());
                   MVIO_ASSERT(i + 1 < s.t_ns.size(), "no frame at {:.1f} s of {:.1f} s", f * T, T);
                   return i;
                 };
                 const std::size_t a = idx(0.3), b = idx(0.6);
                 std::swap(s.t_ns[a], s.t_ns[a + 1]);
                 std::swap(s.render_t_ns[a], s.render_t_ns[a + 1]);
                 std::swap(s.edit[a], s.edit[a + 1]);
                 const auto pos = static_cast<std::ptrdiff_t>(b);
                 s.t_ns.insert(s.t_ns.begin() + pos, s.t_ns[b]);
                 s.render_t_ns.insert(s.render_t_ns.begin() + pos, s.render_t_ns[b]);
                 s.edit.insert(s.edit.begin() + pos, s.edit[b]);
               },
               0.5, 2, "", true, 0.0, 0});
  c.push_back({"imu_nan", "one IMU sample with NaN readings in each second",
               "the NaN samples are refused and counted; nothing non-finite downstream",
               [](SensorStreams& s) {
                 for (std::size_t k = 100; k < s.imu.size(); k += 200) s.imu[k].acc_b.x() = NAN;
               },
               0.5, 5, "", true, 0.0, 0});
  c.push_back({"black_frames",
               fmt::format("one black frame at {:.1f} s, five at {:.1f} s", 0.35 * T, 0.7 * T),
               "tracking is lost for those frames and recovers; keeps running",
               [T](SensorStreams& s) {
                 editFrames(s, at(T, 0.35), at(T, 0.35) + secondsToNs(0.05), Edit::kBlack);
                 editFrames(s, at(T, 0.7), at(T, 0.7) + secondsToNs(0.25), Edit::kBlack);
               },
               0.5, 0, "", true, 0.0, 0});
  c.push_back({"blur_burst", fmt::format("10 frames (0.5 s) blurred (Gaussian, sigma 4 px) from {:.1f} s", 0.45 * T),
               "fewer tracks during the burst; keeps running",
               [T](SensorStreams& s) {
                 editFrames(s, at(T, 0.45), at(T, 0.45) + secondsToNs(0.5), Edit::kBlur);
               },
               0.5, 0, "", true, 0.0, 0});
  for (int ms : {-20, 5, 10, 20}) {
    c.push_back({fmt::format("time_offset_{}ms", ms),
                 ms < 0 ? fmt::format("camera timestamps {} ms early against the IMU", -ms)
                        : fmt::format("camera timestamps {} ms late against the IMU", ms),
                 "keeps running; accuracy degrades with the offset",
                 [ms](SensorStreams& s) {
                   for (auto& t : s.t_ns) t += static_cast<Timestamp>(ms) * 1000000;
                 },
                 ms >= 20 ? 1.0 : 0.6, 0, "", true, 0.0, 0});
  }
  c.push_back({"frames_frozen",
               fmt::format("the camera repeats one image (byte for byte) for 1 s from {:.1f} s: a stalled driver", 0.55 * T),
               "not taken for rest (no zero-velocity update: the IMU moves); the image "
               "contradicts the IMU: detected as divergence, re-initialised",
               [T](SensorStreams& s) {
                 const Timestamp a = at(T, 0.55);
                 editFrames(s, a + secondsToNs(0.05), a + secondsToNs(1.0), Edit::kRepeat);
               },
               // Measured (seed 1, 20 s): "diverged" at 11.20 s, initialised again at
               // 14.05 s, ATE after it 0.251 m.
               0.5, 0, "diverged", true, 0.55 * T, 1});
  c.push_back({"shock_3g", fmt::format("a 3 g accelerometer spike for 10 ms at {:.1f} s", 0.5 * T),
               "keeps running; the estimate absorbs the spike without NaN",
               [T](SensorStreams& s) {
                 const Timestamp a = at(T, 0.5);
                 for (auto& x : s.imu) {
                   if (x.t_ns >= a && x.t_ns < a + secondsToNs(0.01)) x.acc_b += Vec3(3 * 9.81, 0.0, 0.0);
                 }
               },
               1.0, 0, "", true, 0.0, 0});
  c.push_back({"accel_bias_step", fmt::format("the accelerometer bias steps by 4 m/s^2 (x) at {:.1f} s", 0.5 * T),
               "the bias runs away from the estimate: detected as divergence (guards) and re-initialised",
               [T](SensorStreams& s) {
                 const Timestamp a = at(T, 0.5);
                 for (auto& x : s.imu) {
                   if (x.t_ns >= a) x.acc_b.x() += 4.0;
                 }
               },
               5.0, 0, "diverged", false, 0.5 * T});
  c.push_back(staticStartCase(30.0, 15.0));
  c.push_back(stopAndGoCase(10.0, 10.0, 8.0));
  c.push_back(pureRotationCase(sim::PureRotationParams(), 25.0));
  return c;
}

FaultCase staticStartCase(double rest_s, double moving_s) {
  FaultCase c;
  c.name = rest_s == std::round(rest_s) ? fmt::format("static_start_{:.0f}s", rest_s)
                                        : fmt::format("static_start_{}s", rest_s);
  c.description = fmt::format(
      "{:g} s exactly at rest at the circle's first pose, then a 3 s departure onto the "
      "circle ({:g} s in all)",
      rest_s, rest_s + moving_s);
  c.expected =
      "initialises statically after 1 s at rest; zero-velocity updates hold it still (no "
      "drift, no divergence alarm); keeps running once moving";
  c.trajectory = sim::staticStartTrajectory(sim::CircleParams(), rest_s, 3.0);
  c.duration_s = rest_s + moving_s;
  c.rest_from_s = 0.0;
  c.rest_to_s = rest_s;
  // Measured (seed 1): 30 s at rest + 15 s: initialised at 1.2 s, ATE 0.031 m, the position
  // moved 0.017 m at rest, speed at most 0.052 m/s; 5 s + 8 s (the test): 0.080 m, 0.008 m,
  // 0.043 m/s. Before the zero-velocity updates: 45 m and 4.4 m/s at rest.
  c.max_reinitializations = 0;
  c.max_initialized_after_s = 2.0;
  c.max_ate_m = 0.15;
  c.max_rest_drift_m = 0.05;
  c.max_rest_speed = 0.1;
  return c;
}

FaultCase stopAndGoCase(double stop_at_s, double rest_s, double moving_s) {
  constexpr double kStop = 2.0;  // slowing down, and later speeding up again [s]
  FaultCase c;
  c.name = fmt::format("stop_and_go_{:g}s", rest_s);
  c.description = fmt::format(
      "at {:g} s the body slows to rest over {:g} s, stays at rest for {:g} s, then moves on "
      "along the circle ({:g} s in all)",
      stop_at_s, kStop, rest_s, stop_at_s + 2.0 * kStop + rest_s + moving_s);
  c.expected =
      "no re-initialisation and no divergence alarm; zero-velocity updates hold the smoothed "
      "keyframes within 1 cm at rest (the online positions within 0.1 m: they carry the "
      "smoother's corrections of the motion before); the motion starts again without a jump";
  c.trajectory = sim::stopAndGoTrajectory(sim::CircleParams(), stop_at_s, kStop, rest_s);
  c.duration_s = stop_at_s + 2.0 * kStop + rest_s + moving_s;
  c.rest_from_s = stop_at_s + kStop;
  c.rest_to_s = stop_at_s + kStop + rest_s;
  c.max_reinitializations = 0;
  c.max_ate_m = 0.3;
  c.max_rest_drift_smoothed_m = 0.01;
  c.max_rest_drift_m = 0.1;
  c.max_rest_speed = 0.05;
  return c;
}

FaultCase pureRotationCase(const sim::PureRotationParams& r, double duration_s) {
  MVIO_ASSERT(r.restEnd() + r.stop_s < duration_s, "the turn ({:.1f} s to {:.1f} s) must end "
              "before the sequence ({:.1f} s)", r.restStart(), r.restEnd(), duration_s);
  FaultCase c;
  c.name = "pure_rotation";
  c.description = fmt::format(
      "at {:g} s the body slows to rest over {:g} s, turns in place (yaw 0 -> {:+.0f} -> "
      "{:+.0f} -> 0 deg, {:g} s to {:g} s) and moves on ({:g} s in all)",
      r.stop_at_s, r.stop_s, r.amplitude * 180.0 / M_PI, -r.amplitude * 180.0 / M_PI,
      r.restStart(), r.restEnd(), duration_s);
  c.expected = "keeps estimating every frame through the turn (gyro, landmarks still in view); "
               "little drift, no divergence alarm";
  c.trajectory = sim::pureRotationTrajectory(sim::CircleParams(), r);
  c.duration_s = duration_s;
  c.rest_from_s = r.restStart();
  c.rest_to_s = r.restEnd();
  // Measured (seed 1): the 25 s case: ATE 0.147 m, the position moved 0.165 m during the
  // turn, speed at most 0.146 m/s; the test's 14 s variant: 0.188 m, 0.133 m, 0.160 m/s.
  c.max_reinitializations = 0;
  c.max_ate_m = 0.35;
  c.max_rest_drift_m = 0.3;
  c.max_rest_speed = 0.3;
  return c;
}

FaultOutcome runFaultCase(const FaultRunParams& params, const FaultCase& fault) {
  const auto start = std::chrono::steady_clock::now();
  FaultOutcome out;
  out.name = fault.name.empty() ? "none" : fault.name;
  sim::VioScenarioParams sp = params.scenario;
  if (fault.trajectory) sp.custom_trajectory = fault.trajectory;
  if (fault.duration_s > 0.0) sp.duration_s = fault.duration_s;
  const sim::VioScenario sc = sim::makeVioScenario(sp);
  auto camera = std::make_shared<PinholeRadtan>(sim::scenarioCamera(sp));
  PipelineParams pp = params.pipeline;
  pp.estimator.T_b_c = sc.T_b_c;
  pp.estimator.focal_length = camera->focalLength();
  pp.estimator.imu = sp.imu;
  const sim::Scene scene(sim::sceneParamsFor(sp));
  const sim::Renderer renderer(*camera, sim::RenderOptions());
  // Blurred frames: the renderer's own point-spread function, strong (a motion or focus blur).
  sim::RenderOptions blur_options;
  blur_options.blur_sigma = 4.0;
  const sim::Renderer blurring_renderer(*camera, blur_options);

  SensorStreams s;
  s.imu = sc.imu.samples;
  for (const auto& f : sc.frames) {
    s.t_ns.push_back(f.t_ns);
    s.render_t_ns.push_back(f.t_ns);
    s.edit.push_back(SensorStreams::ImageEdit::kNone);
  }
  if (fault.apply) fault.apply(s);

  VioPipeline vio(pp, camera);
  Trajectory estimate;  // frames after the last re-initialisation
  const auto refuse = [&](const InputError& e) {
    ++out.refused_inputs;
    if (out.refused_messages.size() < 5) out.refused_messages.push_back(e.what());
  };
  struct RestFrame {
    Vec3 p;
    double speed;
    bool keyframe;
    int features;
  };
  std::vector<RestFrame> rest;  // frames estimated in the rest interval, this initialisation
  std::size_t k = 0;
  int reinits = 0;
  GrayImage img;  // the last image handed out (kRepeat hands it out again)
  try {
    for (std::size_t i = 0; i < s.t_ns.size(); ++i) {
      for (; k < s.imu.size() && s.imu[k].t_ns <= s.t_ns[i]; ++k) {
        try {
          vio.addImu(s.imu[k]);
        } catch (const InputError& e) {
          refuse(e);
        }
      }
      const bool blur = s.edit[i] == SensorStreams::ImageEdit::kBlur;
      if (s.edit[i] != SensorStreams::ImageEdit::kRepeat || img.pixels.empty()) {
        img = (blur ? blurring_renderer : renderer)
                  .render(scene, sim::cameraPose(sc, s.render_t_ns[i]),
                          sim::frameNoiseSeed(sp.seed, static_cast<std::int64_t>(i)));
      }
      if (s.edit[i] == SensorStreams::ImageEdit::kBlack) {
        std::fill(img.pixels.begin(), img.pixels.end(), std::uint8_t{0});
      }
      ++out.frames;
      FrameOutput f;
      try {
        f = vio.addFrame(s.t_ns[i], img);
      } catch (const InputError& e) {
        refuse(e);
        continue;
      }
      if (!f.event.empty()) {
        out.events.push_back(fmt::format("{:.2f} s: {}", nsToSeconds(f.t_ns), f.event));
        out.event_t_s.push_back(nsToSeconds(f.t_ns));
        if (out.initialization.empty() && f.event.rfind("initialised", 0) == 0) {
          out.initialization = out.events.back();
        }
      }
      if (f.keyframe) ++out.keyframes;
      if (vio.reinitializations() != reinits) {
        reinits = vio.reinitializations();
        estimate.clear();
        rest.clear();
      }
      if (!f.initialized) continue;
      if (!finiteOutput(f)) {
        ++out.non_finite_outputs;
        continue;
      }
      ++out.frames_estimated;
      out.max_output_speed = std::max(out.max_output_speed, f.v_w.norm());
      if (!out.initialized_after_s) out.initialized_after_s = nsToSeconds(f.t_ns);
      const double t_s = nsToSeconds(s.render_t_ns[i]);
      if (t_s >= fault.rest_from_s && t_s < fault.rest_to_s) {
        rest.push_back({f.T_w_b.translation(), f.v_w.norm(), f.keyframe, f.features});
      }
      TrajectoryState st;
      st.t_ns = f.t_ns;
      st.T_w_b = f.T_w_b;
      estimate.push_back(st);
    }
  } catch (const std::exception& e) {
    out.crashed = true;
    out.crash_message = e.what();
  }
  out.reinitializations = vio.reinitializations();
  if (!out.crashed) {
    std::optional<Vec3> first;
    for (const KeyframeEstimate& e : vio.keyframes()) {
      const double t_s = nsToSeconds(e.t_ns);
      if (t_s < fault.rest_from_s || t_s >= fault.rest_to_s) continue;
      if (!first) first = e.T_w_b.translation();
      out.rest_drift_smoothed_m =
          std::max(out.rest_drift_smoothed_m, (e.T_w_b.translation() - *first).norm());
    }
  }
  if (!rest.empty()) {
    std::vector<int> features;
    for (const RestFrame& r : rest) {
      ++out.rest_frames;
      out.rest_keyframes += r.keyframe ? 1 : 0;
      out.rest_drift_m = std::max(out.rest_drift_m, (r.p - rest.front().p).norm());
      out.rest_max_speed = std::max(out.rest_max_speed, r.speed);
      features.push_back(r.features);
    }
    std::nth_element(features.begin(), features.begin() + static_cast<std::ptrdiff_t>(features.size() / 2),
                     features.end());
    out.rest_median_features = features[features.size() / 2];
  }

  if (estimate.size() >= 2) {
    const Trajectory gt = scenarioGroundTruth(sc);
    eval::EvalOptions eo;
    eo.alignment = eval::Alignment::kSe3;
    eo.segment_lengths_m = {1.0};
    try {
      const eval::EvalResult r = eval::evaluate(estimate, gt, eo);
      out.ate_m = r.ate_m.rmse;
      out.distance_m = r.distance_m;
    } catch (const InputError&) {
      // Fewer than 2 estimates inside the ground truth's span: no ATE, judged below.
    }
  }
  out.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();

  judgeFaultOutcome(fault, &out);
  return out;
}

void judgeFaultOutcome(const FaultCase& fault, FaultOutcome* o) {
  std::vector<std::string> why;
  if (o->crashed) why.push_back("crashed: " + o->crash_message);
  if (o->non_finite_outputs > 0)
    why.push_back(fmt::format("{} non-finite outputs", o->non_finite_outputs));
  if (!o->ate_m) {
    if (fault.needs_trajectory) why.push_back("no trajectory");
  } else if (*o->ate_m > fault.max_ate_m) {
    why.push_back(fmt::format("ATE {:.3f} m above {:.2f} m", *o->ate_m, fault.max_ate_m));
  }
  if (o->refused_inputs < fault.min_refused) {
    why.push_back(fmt::format("{} inputs refused, expected at least {}", o->refused_inputs,
                              fault.min_refused));
  }
  bool required_seen = false, false_alarm = false;
  for (std::size_t k = 0; k < o->events.size(); ++k) {
    const bool diverged = o->events[k].find("diverged") != std::string::npos;
    const bool required = !fault.required_event.empty() &&
                          o->events[k].find(fault.required_event) != std::string::npos;
    if (required && o->event_t_s[k] >= fault.event_after_s) required_seen = true;
    if (diverged && !(required && o->event_t_s[k] >= fault.event_after_s)) false_alarm = true;
  }
  if (!fault.required_event.empty() && !required_seen) {
    why.push_back(fmt::format("no event after {:.1f} s says '{}'", fault.event_after_s,
                              fault.required_event));
  }
  if (false_alarm) why.push_back("a divergence was reported where none was expected");
  if (fault.max_initialized_after_s >= 0.0 &&
      (!o->initialized_after_s || *o->initialized_after_s > fault.max_initialized_after_s)) {
    why.push_back(o->initialized_after_s
                      ? fmt::format("initialised after {:.2f} s, expected by {:.2f} s",
                                    *o->initialized_after_s, fault.max_initialized_after_s)
                      : std::string("never initialised"));
  }
  // A zero-velocity update outside the interval in which the body is still holds a moving
  // estimate back: a false rest.
  for (std::size_t k = 0; k < o->events.size(); ++k) {
    const bool rest_event = o->events[k].find("at rest: zero-velocity") != std::string::npos;
    const double t = o->event_t_s[k];
    if (rest_event && !(t >= fault.rest_from_s && t < fault.rest_to_s)) {
      why.push_back(fmt::format("zero-velocity updates at {:.2f} s, where the body moves", t));
      break;
    }
  }
  if (fault.rest_to_s > fault.rest_from_s) {
    if (o->rest_frames == 0) {
      why.push_back(fmt::format("no frame estimated while at rest ({:.1f} s to {:.1f} s)",
                                fault.rest_from_s, fault.rest_to_s));
    }
    if (o->rest_drift_m > fault.max_rest_drift_m) {
      why.push_back(fmt::format("the position moved {:.3f} m while at rest, above {:.3f} m",
                                o->rest_drift_m, fault.max_rest_drift_m));
    }
    if (o->rest_drift_smoothed_m > fault.max_rest_drift_smoothed_m) {
      why.push_back(fmt::format(
          "the smoothed keyframes moved {:.3f} m while at rest, above {:.3f} m",
          o->rest_drift_smoothed_m, fault.max_rest_drift_smoothed_m));
    }
    if (o->rest_max_speed > fault.max_rest_speed) {
      why.push_back(fmt::format("estimated speed {:.3f} m/s while at rest, above {:.3f} m/s",
                                o->rest_max_speed, fault.max_rest_speed));
    }
  }
  if (fault.max_reinitializations >= 0 && o->reinitializations > fault.max_reinitializations) {
    why.push_back(fmt::format("{} re-initialisations, expected at most {}", o->reinitializations,
                              fault.max_reinitializations));
  }
  o->passed = why.empty();
  o->verdict.clear();
  if (o->passed) o->verdict = "as expected";
  for (const auto& w : why) o->verdict += (o->verdict.empty() ? "" : "; ") + w;
}

}  // namespace mvio
