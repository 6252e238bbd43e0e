#include <mvio/pipeline/vio_pipeline.h>

#include <algorithm>
#include <cmath>
#include <chrono>
#include <unordered_map>

#include <fmt/format.h>

#include <mvio/core/error.h>

namespace mvio {
namespace {

/// A re-initialisation continues from the last good estimate propagated by the IMU over at
/// most this long [s].
constexpr double kMaxRestartPropagationS = 10.0;

double msSince(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}

}  // namespace

VioPipeline::VioPipeline(const PipelineParams& params, std::shared_ptr<const CameraModel> camera)
    : params_(params), camera_(camera), tracker_(params.frontend, camera) {}

VioPipeline::~VioPipeline() = default;

void VioPipeline::addImu(const ImuSample& s) {
  if (!imu_.empty() && s.t_ns <= imu_.back().t_ns) {
    throw InputError("VioPipeline::addImu", 0, "t_ns",
                     fmt::format("IMU timestamp {} does not follow {}", s.t_ns, imu_.back().t_ns));
  }
  if (!s.omega_b.allFinite() || !s.acc_b.allFinite()) {
    throw InputError("VioPipeline::addImu", 0, "sample",
                     fmt::format("non-finite IMU sample at {}", s.t_ns));
  }
  imu_.push_back(s);
}

PreintegratedImu VioPipeline::integrate(Timestamp from, Timestamp to, const ImuBias& bias) const {
  PreintegratedImu pim(params_.estimator.imu, bias);
  if (to > from) integrateHeld(&pim, imu_, from, to);
  return pim;
}

std::vector<VisualObservation> VioPipeline::observations(const frontend::FrameResult& f) {
  std::vector<VisualObservation> obs;
  obs.reserve(f.features.size());
  for (const auto& ft : f.features) obs.push_back({ft.track, ft.xy});
  return obs;
}

void VioPipeline::feedImu(Timestamp until) {
  auto it = std::upper_bound(imu_.begin(), imu_.end(), fed_until_,
                             [](Timestamp t, const ImuSample& x) { return t < x.t_ns; });
  for (; it != imu_.end() && it->t_ns <= until; ++it) estimator_->addImu(*it);
  fed_until_ = until;
}

bool VioPipeline::isKeyframe(const frontend::FrameResult& f,
                             const PreintegratedImu& since_kf) const {
  const double dt = nsToSeconds(f.t_ns - last_keyframe_.t_ns);
  if (dt < params_.keyframe_min_interval_s) return false;
  if (dt >= params_.keyframe_max_interval_s) return true;
  std::unordered_map<std::uint64_t, Vec2> at_kf;
  for (const auto& ft : last_keyframe_.features) at_kf.emplace(ft.track, ft.uv);
  const SO3 R_kf_cur = frontend::cameraRotationFromBody(SO3::projected(since_kf.deltaR()),
                                                        params_.estimator.T_b_c.rotation());
  std::vector<double> parallax;
  for (const auto& ft : f.features) {
    const auto it = at_kf.find(ft.track);
    if (it == at_kf.end()) continue;
    const auto pred = frontend::predictPixel(*camera_, it->second, R_kf_cur);
    if (pred) parallax.push_back((*pred - ft.uv).norm());
  }
  if (parallax.size() <
      params_.keyframe_min_shared * static_cast<double>(last_keyframe_.features.size())) {
    return true;
  }
  if (parallax.empty()) return false;
  const auto mid = parallax.begin() + static_cast<std::ptrdiff_t>(parallax.size() / 2);
  std::nth_element(parallax.begin(), mid, parallax.end());
  return *mid >= params_.keyframe_parallax_px;
}

void VioPipeline::continueWorldFrame(Timestamp t0_ns, std::vector<NavState>* states) const {
  if (!last_good_ || states->empty()) return;
  NavState from(last_good_->T_w_b, last_good_->v_w);
  // Propagated by the IMU over at most kMaxRestartPropagationS: beyond, the last good
  // position itself is nearer than an integration of seconds of readings with an old bias.
  if (t0_ns > last_good_->t_ns &&
      nsToSeconds(t0_ns - last_good_->t_ns) <= kMaxRestartPropagationS) {
    const PreintegratedImu pim = integrate(last_good_->t_ns, t0_ns, last_good_->bias);
    if (pim.numSamples() > 0) from = pim.predict(from, last_good_->bias);
  }
  // The yaw about gravity of the rotation between the two: well defined whatever the body's
  // axes (EuRoC's body x points up, so the heading of one axis would not be).
  const NavState& first = states->front();
  const Mat3 D = from.rotation().matrix() * first.rotation().matrix().transpose();
  const SO3 Rz = SO3::exp(Vec3(0.0, 0.0, std::atan2(D(1, 0), D(0, 0))));
  const Vec3 p0 = first.position();
  for (NavState& x : *states) {
    x = NavState(Rz * x.rotation(), Rz * (x.position() - p0) + from.position(), Rz * x.velocity());
  }
}

void VioPipeline::startEstimator(const std::vector<PendingKeyframe>& window,
                                 const std::vector<NavState>& initial_states,
                                 const std::vector<ImuBias>& biases, FrameOutput* out) {
  std::vector<NavState> states = initial_states;
  continueWorldFrame(window[0].t_ns, &states);
  EstimatorParams ep = params_.estimator;
  ep.prior_rotation_sigma = params_.init_rotation_sigma;
  ep.prior_velocity_sigma = params_.init_velocity_sigma;
  ep.prior_gyro_bias_sigma = params_.init_gyro_bias_sigma;
  ep.prior_accel_bias_sigma = params_.init_accel_bias_sigma;
  estimator_ = std::make_unique<Estimator>(ep, window[0].t_ns, states[0], biases[0]);
  estimator_->observeFirst(window[0].obs);
  // The sample at or before t0 is held from t0 on (as the alignment integrated it).
  {
    const auto it = std::upper_bound(imu_.begin(), imu_.end(), window[0].t_ns,
                                     [](Timestamp t, const ImuSample& x) { return t < x.t_ns; });
    if (it != imu_.begin()) estimator_->addImu(*std::prev(it));
  }
  fed_until_ = window[0].t_ns;
  last_estimate_ = estimator_->first();
  for (std::size_t k = 1; k < window.size(); ++k) {
    feedImu(window[k].t_ns);
    last_estimate_ =
        estimator_->addKeyframe(window[k].t_ns, window[k].obs, std::pair{states[k], biases[k]});
  }
  last_keyframe_ = window.back();
  out->keyframe = true;
}

std::optional<int> VioPipeline::stillFrames(Timestamp from, Timestamp to) const {
  int n = 0;
  for (auto it = flow_.rbegin(); it != flow_.rend() && it->first >= from; ++it) {
    if (it->first > to) continue;
    if (it->second > params_.static_max_flow_px) return std::nullopt;
    ++n;
  }
  return n;
}

bool VioPipeline::imageStill(Timestamp t_ns) const {
  const auto n = stillFrames(t_ns - secondsToNs(params_.static_init.window_s), t_ns);
  // Enough frames to judge: at least half the window at 10 Hz.
  return n && *n >= static_cast<int>(5.0 * params_.static_init.window_s);
}

bool VioPipeline::atRest(const frontend::FrameResult& f) const {
  const Timestamp from = last_keyframe_.t_ns, to = f.t_ns;
  // The image as a whole has not moved since the keyframe: a slow turn or drift could keep
  // every frame's flow small and still add up.
  std::unordered_map<std::uint64_t, Vec2> at_kf;
  for (const auto& ft : last_keyframe_.features) at_kf.emplace(ft.track, ft.uv);
  std::vector<double> moved;
  for (const auto& ft : f.features) {
    const auto it = at_kf.find(ft.track);
    if (it != at_kf.end()) moved.push_back((ft.uv - it->second).norm());
  }
  if (moved.size() < 10) return false;
  const auto mid = moved.begin() + static_cast<std::ptrdiff_t>(moved.size() / 2);
  std::nth_element(moved.begin(), mid, moved.end());
  if (*mid > params_.static_max_flow_px) return false;
  const auto frames = stillFrames(from + 1, to);  // the frames after the keyframe
  if (!frames || *frames < 2) return false;
  // The static start's test on the interval's IMU (from the sample at or before `from`).
  auto it = std::upper_bound(imu_.begin(), imu_.end(), from,
                             [](Timestamp t, const ImuSample& x) { return t < x.t_ns; });
  if (it == imu_.begin()) return false;
  std::vector<ImuSample> window;
  for (--it; it != imu_.end() && it->t_ns <= to; ++it) window.push_back(*it);
  StaticInitParams test = params_.static_init;
  test.window_s = nsToSeconds(window.back().t_ns - window.front().t_ns);
  return staticInitialize(window, params_.estimator.imu, test).has_value();
}

bool VioPipeline::tryInitialize(Timestamp t_ns, FrameOutput* out) {
  const auto start = std::chrono::steady_clock::now();
  const PendingKeyframe& current = window_.back();
  bool done = false;
  if (params_.allow_static_init && imageStill(t_ns)) {
    std::vector<ImuSample> upto;
    for (const ImuSample& s : imu_) {
      if (s.t_ns <= t_ns) upto.push_back(s);
    }
    std::string why;
    if (const auto s = staticInitialize(upto, params_.estimator.imu, params_.static_init, &why)) {
      // At rest: the state at the frame is the state at the last IMU sample.
      try {
        startEstimator({current}, {s->x}, {s->bias}, out);
        out->event = "initialised: " + s->report;
        done = true;
      } catch (const InputError& e) {
        estimator_.reset();
        out->keyframe = false;
        out->event = std::string("not initialised yet: ") + e.what();
      }
    }
  }
  if (!done && static_cast<int>(window_.size()) >= params_.init_keyframes) {
    std::vector<WindowKeyframe> w;
    for (const auto& k : window_) w.push_back({k.t_ns, k.obs});
    const AlignmentResult r = alignVisualInertial(w, imu_, params_.estimator, params_.alignment);
    if (r.ok) {
      // Gravity and velocity at the window's first keyframe, in its body frame: the alignment
      // is accepted when the previous attempt (one keyframe fewer) agrees with it, so a
      // window too short to hold the scale and gravity grows until it does.
      const Mat3 Rt = r.states.front().rotation().matrix().transpose();
      const Vec3 down = Rt * params_.estimator.imu.gravity_w.normalized();
      const Vec3 v0 = Rt * r.states.front().velocity();
      bool agrees = false;
      std::string disagreement;
      if (prev_alignment_ && prev_alignment_->first_t == window_.front().t_ns) {
        const double angle =
            std::acos(std::clamp(down.dot(prev_alignment_->down), -1.0, 1.0)) * 180.0 / M_PI;
        const double dv = (v0 - prev_alignment_->v0).norm();
        agrees = angle <= params_.init_agreement_deg &&
                 dv <= params_.init_agreement_velocity * std::max(0.5, v0.norm());
        disagreement = fmt::format(
            "gravity {:.2f} deg and velocity {:.2f} m/s from the previous "
            "window's",
            angle, dv);
      }
      if (agrees || params_.init_agreement_deg <= 0.0) {
        try {
          startEstimator(window_, r.states, r.biases, out);
          out->event = "initialised: " + r.why;
          done = true;
        } catch (const InputError& e) {
          estimator_.reset();
          out->keyframe = false;
          out->event =
              std::string("not initialised yet: the estimator refused the window: ") + e.what();
          window_.erase(window_.begin());
          prev_alignment_.reset();
        }
      } else {
        prev_alignment_ = PrevAlignment{window_.front().t_ns, down, v0};
        out->event =
            "not initialised yet: " +
            (disagreement.empty() ? std::string("first alignment, to be confirmed") : disagreement);
        if (static_cast<int>(window_.size()) >= params_.init_max_keyframes) {
          // Slide, keeping this attempt's view of the new first keyframe to compare with.
          const Mat3 R1t = r.states[1].rotation().matrix().transpose();
          prev_alignment_ =
              PrevAlignment{window_[1].t_ns, R1t * params_.estimator.imu.gravity_w.normalized(),
                            R1t * r.states[1].velocity()};
          window_.erase(window_.begin());
        }
      }
    } else {
      out->event = "not initialised yet: " + r.why;
      window_.erase(window_.begin());
      prev_alignment_.reset();
    }
  }
  out->backend_ms += msSince(start);
  if (done) {
    window_.clear();
    prev_alignment_.reset();
  }
  return done;
}

std::string VioPipeline::divergence(const KeyframeEstimate& e) {
  const int seen = e.vision_inliers + e.vision_outliers;
  if (seen >= 20 && e.vision_outliers > params_.max_vision_outlier_fraction * seen) {
    if (++vision_rejected_keyframes_ >= 2) {
      vision_rejected_keyframes_ = 0;
      return fmt::format(
          "{} of the {} landmarks seen are outliers at the last linearisation (the IMU "
          "prediction or the estimate) at two keyframes in a row "
          "(guards.max_vision_outlier_fraction {})",
          e.vision_outliers, seen, params_.max_vision_outlier_fraction);
    }
  } else {
    vision_rejected_keyframes_ = 0;
  }
  const double speed = e.v_w.norm();
  if (!std::isfinite(speed) || speed > params_.max_speed) {
    return fmt::format("speed {:.1f} m/s above guards.max_speed {} m/s", speed, params_.max_speed);
  }
  const double bg = e.bias.gyro().cwiseAbs().maxCoeff();
  if (!std::isfinite(bg) || bg > params_.max_gyro_bias) {
    return fmt::format("gyroscope bias {:.3f} rad/s above guards.max_gyro_bias {} rad/s", bg,
                       params_.max_gyro_bias);
  }
  const double ba = e.bias.acc().cwiseAbs().maxCoeff();
  if (!std::isfinite(ba) || ba > params_.max_accel_bias) {
    return fmt::format("accelerometer bias {:.3f} m/s^2 above guards.max_accel_bias {} m/s^2", ba,
                       params_.max_accel_bias);
  }
  return {};
}

void VioPipeline::reset(const std::string& why, FrameOutput* out) {
  // The segment's keyframes up to the last good one (none if the segment never had one:
  // its world frame is not the run's).
  if (estimator_ && last_good_) {
    for (std::size_t i = 0; i < estimator_->numKeyframes(); ++i) {
      KeyframeEstimate e = estimator_->estimate(i);
      if (e.t_ns > last_good_->t_ns) break;
      if (!e.T_w_b.translation().allFinite() || !e.v_w.allFinite()) continue;
      if (!earlier_keyframes_.empty() && e.t_ns <= earlier_keyframes_.back().t_ns) continue;
      earlier_keyframes_.push_back(std::move(e));
    }
  }
  estimator_.reset();
  window_.clear();
  prev_alignment_.reset();
  ++reinitializations_;
  vision_rejected_keyframes_ = 0;
  zero_velocity_ = false;
  out->event = "re-initialising: " + why;
}

FrameOutput VioPipeline::addFrame(Timestamp t_ns, const GrayImage& image) {
  FrameOutput out;
  out.t_ns = t_ns;
  if (last_frame_ && t_ns <= *last_frame_) {
    throw InputError("VioPipeline::addFrame", 0, "t_ns",
                     fmt::format("frame timestamp {} does not follow {}", t_ns, *last_frame_));
  }
  if (imu_.empty() || imu_.front().t_ns > t_ns) {
    // Nothing to propagate with yet: track only.
    const frontend::FrameResult f = tracker_.track(t_ns, image);
    out.frontend_ms = f.ms;
    out.features = static_cast<int>(f.features.size());
    last_frame_ = t_ns;
    out.event = "waiting for IMU";
    return out;
  }
  // The gyro's rotation since the previous frame seeds KLT.
  std::optional<SO3> R_prev_cur;
  const ImuBias bias = estimator_ ? last_estimate_.bias : ImuBias();
  if (last_frame_) {
    const PreintegratedImu pim = integrate(*last_frame_, t_ns, bias);
    if (pim.numSamples() > 0) {
      R_prev_cur = frontend::cameraRotationFromBody(SO3::projected(pim.deltaR()),
                                                    params_.estimator.T_b_c.rotation());
    }
  }
  const frontend::FrameResult f = tracker_.track(t_ns, image, R_prev_cur);
  std::optional<PreintegratedImu> since_kf;  // last keyframe to this frame, once initialised
  last_frame_ = t_ns;
  out.frontend_ms = f.ms;
  out.features = static_cast<int>(f.features.size());
  out.tracked = f.tracked;
  out.tracks = f.features;
  {
    std::vector<double> d;
    std::unordered_map<std::uint64_t, Vec2> uv;
    for (const auto& ft : f.features) {
      uv.emplace(ft.track, ft.uv);
      const auto it = prev_uv_.find(ft.track);
      if (it != prev_uv_.end()) d.push_back((ft.uv - it->second).norm());
    }
    prev_uv_ = std::move(uv);
    if (d.size() >= 10) {
      std::nth_element(d.begin(), d.begin() + static_cast<std::ptrdiff_t>(d.size() / 2), d.end());
      flow_.emplace_back(t_ns, d[d.size() / 2]);
    } else {
      flow_.emplace_back(t_ns, 1e9);  // no evidence of stillness
    }
    if (flow_.size() > 400) flow_.erase(flow_.begin(), flow_.begin() + 200);
  }
  if (!f.ok()) {
    if (lost_since_ < 0) lost_since_ = t_ns;
    out.event = fmt::format("tracking lost ({} features)", f.features.size());
    if (estimator_ && nsToSeconds(t_ns - lost_since_) > params_.reinit_after_s) {
      reset(fmt::format("no usable features for {:.1f} s", nsToSeconds(t_ns - lost_since_)), &out);
      lost_since_ = -1;
    }
  } else {
    lost_since_ = -1;
  }

  if (!estimator_) {
    const PendingKeyframe pk{t_ns, observations(f), f.features};
    if (window_.empty() ||
        nsToSeconds(t_ns - window_.back().t_ns) >= params_.init_keyframe_interval_s) {
      window_.push_back(pk);
      if (!tryInitialize(t_ns, &out)) return out;
      // The initial estimate answers to the guards too.
      if (const std::string why = divergence(last_estimate_); !why.empty()) {
        reset("diverged at initialisation: " + why, &out);
        return out;
      }
    } else {
      return out;
    }
  } else if (since_kf = integrate(last_estimate_.t_ns, t_ns, last_estimate_.bias);
             isKeyframe(f, *since_kf)) {
    const auto start = std::chrono::steady_clock::now();
    feedImu(t_ns);
    std::optional<AtRest> rest;
    const auto predictedSpeed = [&] {
      return since_kf->predict(NavState(last_estimate_.T_w_b, last_estimate_.v_w),
                               last_estimate_.bias)
          .velocity()
          .norm();
    };
    if (params_.zero_velocity_sigma > 0.0 && since_kf->numSamples() > 0 &&
        predictedSpeed() <= params_.zero_velocity_max_speed && atRest(f)) {
      rest = AtRest{params_.zero_velocity_sigma,
                    params_.static_max_flow_px / params_.estimator.focal_length,
                    params_.zero_velocity_sigma * nsToSeconds(t_ns - last_keyframe_.t_ns)};
    }
    const bool at_rest = rest.has_value();
    try {
      last_estimate_ = estimator_->addKeyframe(t_ns, observations(f), std::nullopt, rest);
      last_keyframe_ = {t_ns, observations(f), f.features};
      out.keyframe = true;
    } catch (const InputError& e) {
      reset(e.what(), &out);
      out.backend_ms = msSince(start);
      return out;
    }
    out.backend_ms = msSince(start);
    if (const std::string why = divergence(last_estimate_); !why.empty()) {
      reset("diverged: " + why, &out);
      return out;
    }
    if (at_rest != zero_velocity_ && out.event.empty()) {
      out.event = at_rest ? "at rest: zero-velocity updates" : "moving: zero-velocity updates end";
    }
    zero_velocity_ = at_rest;
  }

  out.initialized = true;
  if (out.keyframe) {
    out.T_w_b = last_estimate_.T_w_b;
    out.v_w = last_estimate_.v_w;
    out.bias = last_estimate_.bias;
    out.pose_covariance = last_estimate_.pose_covariance;
  } else {
    // Not a keyframe: since_kf holds the IMU from the last keyframe to this frame.
    const PreintegratedImu& pim = *since_kf;
    const NavState x =
        pim.numSamples() > 0
            ? pim.predict(NavState(last_estimate_.T_w_b, last_estimate_.v_w), last_estimate_.bias)
            : NavState(last_estimate_.T_w_b, last_estimate_.v_w);
    if (zero_velocity_ && x.velocity().norm() <= params_.zero_velocity_max_speed && atRest(f)) {
      // Still at rest since a keyframe at rest: the body is where that keyframe is. The IMU
      // prediction would integrate the accelerometer bias's error instead (centimetres in a
      // keyframe interval).
      out.T_w_b = last_estimate_.T_w_b;
      out.v_w = Vec3::Zero();
    } else {
      out.T_w_b = x.pose();
      out.v_w = x.velocity();
    }
    out.bias = last_estimate_.bias;
  }
  if (!out.T_w_b.translation().allFinite() || !out.v_w.allFinite() ||
      !out.T_w_b.rotation().matrix().allFinite() || !out.bias.vector().allFinite()) {
    reset("the estimate became non-finite", &out);
    out.initialized = false;
    return out;
  }
  if (out.keyframe) last_good_ = last_estimate_;
  // Drop IMU samples no one needs any more (keep a static-initialisation window).
  if (imu_.size() > 4000) {
    // (last_good_ is last_estimate_ here: IMU is trimmed only while initialised, and every
    // keyframe that passes the guards, the first one included, becomes the last good one.)
    const Timestamp keep = std::min(last_estimate_.t_ns, t_ns) - secondsToNs(2.0);
    const auto it =
        std::find_if(imu_.begin(), imu_.end(), [&](const ImuSample& s) { return s.t_ns >= keep; });
    if (it != imu_.begin() && it != imu_.end()) imu_.erase(imu_.begin(), std::prev(it));
  }
  return out;
}

std::vector<KeyframeEstimate> VioPipeline::keyframes() const {
  std::vector<KeyframeEstimate> out = earlier_keyframes_;
  if (!estimator_) return out;
  for (std::size_t i = 0; i < estimator_->numKeyframes(); ++i)
    out.push_back(estimator_->estimate(i));
  return out;
}

}  // namespace mvio
