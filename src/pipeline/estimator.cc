#include <algorithm>
#include <cmath>
#include <chrono>
#include <optional>

#include <Eigen/Cholesky>
#include <fmt/format.h>

#include <mvio/core/error.h>
#include <mvio/pipeline/estimator.h>

namespace mvio {
namespace {

Key X(std::size_t i) { return symbol('x', i); }
Key V(std::size_t i) { return symbol('v', i); }
Key B(std::size_t i) { return symbol('b', i); }

/// Longest hold of one IMU reading integrated as one step [s], the step a longer hold is split
/// into [s], and the most steps one hold is split into (longer holds take longer steps).
constexpr double kMaxHeldStepS = 0.01;
constexpr double kHeldSubstepS = 0.005;
constexpr double kMaxHeldSubsteps = 12000.0;

}  // namespace

Estimator::Estimator(const EstimatorParams& params, Timestamp t0_ns, const NavState& x0,
                     const ImuBias& b0)
    : params_(params), isam_(std::make_unique<Isam2>(params.isam2)), pim_(params.imu, b0,
           params.combined_imu_factor ? ImuCovariance::kWithBiasRandomWalk
                                      : ImuCovariance::kMeasurementNoise), integrated_until_(t0_ns) {
  Mat15 cov = Mat15::Zero();
  const auto sq = [](double s) { return s * s; };
  cov.diagonal() << Vec3::Constant(sq(params.prior_rotation_sigma)),
      Vec3::Constant(sq(params.prior_position_sigma)),
      Vec3::Constant(sq(params.prior_velocity_sigma)),
      Vec3::Constant(sq(params.prior_gyro_bias_sigma)),
      Vec3::Constant(sq(params.prior_accel_bias_sigma));
  FactorGraph g;
  g.emplace<StatePriorFactor>(X(0), V(0), B(0), x0.pose(), x0.velocity(), b0, cov);
  Values v;
  v.insert(X(0), x0.pose());
  v.insert(V(0), x0.velocity());
  v.insert(B(0), b0);
  const Isam2Result r = isam_->update(g, v);
  MVIO_ASSERT(r.ok(), "the prior alone failed: {}", r.message);
  keyframe_times_.push_back(t0_ns);
  first_ = estimate(0);
}

void Estimator::integrateUntil(Timestamp t_ns) {
  if (!last_imu_ || t_ns <= integrated_until_) return;
  // A reading held longer than kMaxHeldStepS is integrated in equal steps of at most
  // kHeldSubstepS: a keyframe interval inside an IMU gap the reader bridged still has the
  // samples its factor needs (one held step alone makes dp and dv fully correlated and
  // Sigma_ij singular). Past max_imu_gap_s after its sample the reading is no measurement of
  // the motion any more: each step then adds the held reading's error, whose variance grows
  // with the time tau since the sample (gap_*_sigma^2 tau / step), so that over a gap of T
  // the velocity and rotation errors reach about gap_*_sigma * T / sqrt(2).
  const double dt = nsToSeconds(t_ns - integrated_until_);
  const double held_from = nsToSeconds(integrated_until_ - last_imu_->t_ns);  // tau at the start
  if (dt <= kMaxHeldStepS && held_from + dt <= params_.max_imu_gap_s) {
    pim_.integrate(last_imu_->omega_b, last_imu_->acc_b, dt);
  } else {
    const int steps =
        static_cast<int>(std::min(std::ceil(dt / kHeldSubstepS), kMaxHeldSubsteps));
    const double step = dt / steps;
    for (int k = 0; k < steps; ++k) {
      const double tau = held_from + (k + 1) * step;
      const double grow = tau > params_.max_imu_gap_s ? tau / step : 0.0;
      pim_.integrate(last_imu_->omega_b, last_imu_->acc_b, step,
                     params_.gap_gyro_sigma * params_.gap_gyro_sigma * grow,
                     params_.gap_accel_sigma * params_.gap_accel_sigma * grow);
    }
  }
  integrated_until_ = t_ns;
}

void Estimator::addImu(const ImuSample& s) {
  if (last_imu_ && s.t_ns <= last_imu_->t_ns) {
    throw InputError("Estimator::addImu", 0, "t_ns",
                     fmt::format("IMU timestamp {} does not follow {}", s.t_ns, last_imu_->t_ns));
  }
  if (s.t_ns > keyframe_times_.back()) {
    // The previous sample is held from where integration stopped up to this one.
    integrateUntil(s.t_ns);
  }
  integrated_until_ = std::max(integrated_until_, s.t_ns);
  last_imu_ = s;
}

void Estimator::observeFirst(const std::vector<VisualObservation>& obs) {
  MVIO_ASSERT(keyframe_times_.size() == 1, "observeFirst after the second keyframe");
  for (const VisualObservation& o : obs) {
    Landmark& l = landmarks_[o.landmark];
    if (!l.poses.empty()) continue;  // one observation per keyframe
    l.poses.push_back(X(0));
    l.xy.push_back(o.xy);
  }
}

KeyframeEstimate Estimator::addKeyframe(
    Timestamp t_ns, const std::vector<VisualObservation>& obs,
    const std::optional<std::pair<NavState, ImuBias>>& initial,
    const std::optional<AtRest>& at_rest) {
  const auto start = std::chrono::steady_clock::now();
  if (t_ns <= keyframe_times_.back()) {
    throw InputError(
        "Estimator::addKeyframe", 0, "t_ns",
        fmt::format("keyframe time {} does not follow {}", t_ns, keyframe_times_.back()));
  }
  integrateUntil(t_ns);
  if (pim_.numSamples() < 2) {
    throw InputError("Estimator::addKeyframe", 0, "imu",
                     fmt::format("fewer than 2 IMU samples between keyframes at {} and {} ns",
                                 keyframe_times_.back(), t_ns));
  }
  const std::size_t i = keyframe_times_.size() - 1, j = i + 1;

  // Initial values from the IMU prediction off the current estimate of keyframe i.
  const Pose3 T_i = isam_->estimate<Pose3>(X(i));
  const Vec3 v_i = isam_->estimate<Vec3>(V(i));
  const ImuBias b_i = isam_->estimate<ImuBias>(B(i));
  const NavState pred = pim_.predict(NavState(T_i, v_i), b_i);
  Values values;
  values.insert(X(j), initial ? initial->first.pose() : pred.pose());
  values.insert(V(j), initial ? initial->first.velocity() : pred.velocity());
  values.insert(B(j), initial ? initial->second : b_i);

  FactorGraph g;
  if (params_.combined_imu_factor) {
    g.emplace<CombinedImuFactor>(X(i), V(i), X(j), V(j), B(i), B(j), pim_);
  } else {
    g.emplace<ImuFactor>(X(i), V(i), X(j), V(j), B(i), pim_);
    g.emplace<BiasRandomWalkFactor>(B(i), B(j), pim_.dt(), params_.imu);
  }
  if (at_rest) {
    g.emplace<PriorFactor<Vec3>>(V(j), Vec3::Zero(),
                                 NoiseModel::isotropic(3, at_rest->velocity_sigma));
    VecX sigmas(6);
    sigmas << Vec3::Constant(at_rest->rotation_sigma), Vec3::Constant(at_rest->position_sigma);
    g.emplace<PoseBetweenFactor>(X(i), X(j), Pose3(), NoiseModel::diagonal(sigmas));
  }
  const std::size_t num_state_factors = g.size();  // the IMU factor(s), the rest factors

  // Structureless factors: a landmark seen from two keyframes gets one; when it gains an
  // observation its factor is replaced.
  const double sigma = params_.pixel_sigma / params_.focal_length;
  std::vector<std::size_t> remove;
  std::vector<std::uint64_t> added_for;
  for (const VisualObservation& o : obs) {
    Landmark& l = landmarks_[o.landmark];
    if (params_.segment_observations > 0 && l.factor &&
        l.poses.size() >= static_cast<std::size_t>(params_.segment_observations)) {
      // The segment is full: its factor stays in the graph as it is; a new one begins here.
      l.poses.clear();
      l.xy.clear();
      l.factor.reset();
    }
    l.poses.push_back(X(j));
    l.xy.push_back(o.xy);
    if (l.poses.size() < static_cast<std::size_t>(params_.min_observations)) continue;
    if (l.factor) remove.push_back(*l.factor);
    const std::size_t views =
        params_.max_observations > 0
            ? std::min(l.poses.size(), static_cast<std::size_t>(params_.max_observations))
            : l.poses.size();
    TriangulationOptions options = params_.triangulation;
    if (views == 2) {
      options.min_parallax_deg =
          std::max(options.min_parallax_deg, params_.two_view_min_parallax_deg);
    }
    const auto first = static_cast<std::ptrdiff_t>(l.poses.size() - views);
    g.emplace<StructurelessVisionFactor>(std::vector<Key>(l.poses.begin() + first, l.poses.end()),
                                         std::vector<Vec2>(l.xy.begin() + first, l.xy.end()),
                                         sigma, params_.T_b_c, options);
    added_for.push_back(o.landmark);
  }
  const bool warm = j < static_cast<std::size_t>(std::max(0, params_.warmup_keyframes));
  const Isam2Result r = isam_->update(g, values, remove, newestStates(i, warm));
  if (!r.ok()) {
    for (const VisualObservation& o : obs) {  // undo the bookkeeping
      Landmark& l = landmarks_[o.landmark];
      l.poses.pop_back();
      l.xy.pop_back();
    }
    throw InputError("Estimator::addKeyframe", 0, "",
                     fmt::format("back-end update failed at keyframe {}: {}", j, r.message));
  }
  const int steps = warm || !params_.extra_updates_warmup_only ? params_.extra_updates : 0;
  for (int k = 0; k < steps; ++k) {
    const Isam2Result extra = isam_->update({}, {}, {}, newestStates(j, warm));
    if (!extra.ok()) {
      throw InputError("Estimator::addKeyframe", 0, "",
                       fmt::format("back-end step failed at keyframe {}: {}", j, extra.message));
    }
  }
  // new_factor_indices follow the order of g: the state factors, then one per landmark.
  for (std::size_t k = 0; k < added_for.size(); ++k) {
    Landmark& l = landmarks_[added_for[k]];
    if (!l.factor) ++active_vision_factors_;
    l.factor = r.new_factor_indices[num_state_factors + k];
  }
  keyframe_times_.push_back(t_ns);
  pim_.reset(isam_->estimate<ImuBias>(B(j)));
  KeyframeEstimate e = estimate(j);
  for (std::uint64_t id : added_for) {
    const auto& f = isam_->factors().factors().at(*landmarks_.at(id).factor);
    const auto* sv = dynamic_cast<const StructurelessVisionFactor*>(f.get());
    if (!sv) continue;
    if (sv->status() == TriangulationStatus::kValid) ++e.vision_inliers;
    if (sv->status() == TriangulationStatus::kOutlier) ++e.vision_outliers;
  }
  if (params_.max_keyframes > 0 &&
      keyframesInGraph() >= static_cast<std::size_t>(params_.max_keyframes)) {
    marginalizeAllButNewest();
    e.keyframes_in_graph = keyframesInGraph();
    e.vision_factors = active_vision_factors_;
  }
  e.update = r;
  e.update_ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
  return e;
}

std::vector<Key> Estimator::newestStates(std::size_t newest, bool warm) const {
  // Keyframes first_in_graph_ .. newest are in the graph.
  const std::size_t all = newest + 1 - first_in_graph_;
  const std::size_t n =
      warm ? all : std::min(static_cast<std::size_t>(std::max(0, params_.relinearize_newest)), all);
  std::vector<Key> keys;
  for (std::size_t i = newest + 1 - n; i <= newest; ++i) keys.insert(keys.end(), {X(i), V(i), B(i)});
  return keys;
}

void Estimator::marginalizeAllButNewest() {
  const std::size_t j = keyframe_times_.size() - 1;
  std::vector<KeyframeEstimate> done;  // appended only once the restart has succeeded
  for (std::size_t i = first_in_graph_; i < j; ++i) {
    KeyframeEstimate e = estimate(i);
    e.update = {};
    done.push_back(std::move(e));
  }
  // The joint marginal of (T_j, v_j, b_j) in the tangent order [dphi, dp, dv, db_g, db_a]
  // of StatePriorFactor, at the linearisation point; the prior's mean is the estimate. The
  // two differ by the last Delta: after the warm-up, with one step per keyframe
  // (extra_updates_warmup_only), that is the newest state's first Gauss-Newton step from its
  // IMU prediction (centimetres on the simulated sequence), which moves the Jacobians the
  // covariance is built from very little.
  const MatX cov = isam_->jointMarginalCovariance({X(j), V(j), B(j)});
  const Mat15 sym = 0.5 * (cov + cov.transpose());
  if (!sym.allFinite() || Eigen::LLT<Mat15>(sym).info() != Eigen::Success) {
    throw InputError("Estimator::addKeyframe", 0, "",
                     fmt::format("bounded memory: the marginal covariance of keyframe {} is not "
                                 "positive definite; the keyframe was added and the graph kept "
                                 "whole",
                                 j));
  }
  const Pose3 T = isam_->estimate<Pose3>(X(j));
  const Vec3 v = isam_->estimate<Vec3>(V(j));
  const ImuBias b = isam_->estimate<ImuBias>(B(j));
  auto fresh = std::make_unique<Isam2>(params_.isam2);
  FactorGraph g;
  g.emplace<StatePriorFactor>(X(j), V(j), B(j), T, v, b, sym);
  Values values;
  values.insert(X(j), T);
  values.insert(V(j), v);
  values.insert(B(j), b);
  const Isam2Result r = fresh->update(g, values);
  if (!r.ok()) {
    throw InputError("Estimator::addKeyframe", 0, "",
                     fmt::format("bounded memory: restarting from keyframe {} failed: {}; the "
                                 "keyframe was added and the graph kept whole",
                                 j, r.message));
  }
  isam_ = std::move(fresh);
  for (auto& e : done) marginalized_.push_back(std::move(e));
  first_in_graph_ = j;
  ++marginalizations_;
  // A landmark whose observation at keyframe j has not entered a factor yet keeps it (a
  // later keyframe gives it a factor); one whose observation is in a factor is already in
  // the marginal, and reusing the observation would count it twice: it is done with, as are
  // the landmarks not seen at j.
  active_vision_factors_ = 0;
  for (auto it = landmarks_.begin(); it != landmarks_.end();) {
    Landmark& l = it->second;
    if (l.poses.empty() || l.poses.back() != X(j) || l.factor) {
      it = landmarks_.erase(it);
      continue;
    }
    l.poses.erase(l.poses.begin(), l.poses.end() - 1);
    l.xy.erase(l.xy.begin(), l.xy.end() - 1);
    ++it;
  }
}

KeyframeEstimate Estimator::estimate(std::size_t i) const {
  if (i < first_in_graph_) return marginalized_.at(i);
  KeyframeEstimate e;
  e.index = i;
  e.t_ns = keyframe_times_.at(i);
  e.T_w_b = isam_->estimate<Pose3>(X(i));
  e.v_w = isam_->estimate<Vec3>(V(i));
  e.bias = isam_->estimate<ImuBias>(B(i));
  e.pose_covariance = isam_->marginalCovariance(X(i));
  e.vision_factors = active_vision_factors_;
  e.keyframes_in_graph = keyframesInGraph();
  return e;
}

}  // namespace mvio
