#pragma once
/// The visual-inertial estimator of Knowl 7 with known data association: keyframe states
/// [T_w_b, v_w, b]; a preintegrated IMU factor and a bias random-walk factor between
/// consecutive keyframes; a prior on the first state; one structureless vision factor per
/// landmark, added once it is seen from two keyframes and replaced as it gains
/// observations; one iSAM2 update per keyframe. Synchronous and deterministic.
#include <cstdint>
#include <map>
#include <memory>
#include <optional>
#include <utility>
#include <vector>

#include <mvio/factors/imu_factor.h>
#include <mvio/factors/structureless_vision_factor.h>
#include <mvio/graph/isam2.h>

namespace mvio {

struct EstimatorParams {
  EstimatorParams() {
    // Structureless factors are linearised at the triangulation of the current poses, so
    // poses must be relinearised finely; per-type thresholds (rotation and position differ
    // in units) keep that from relinearising everything. On the simulated sequence: a scalar
    // 0.1 every 10 updates drifted by metres; a scalar 0.01 every update gave 0.087 m at a
    // median of 10.5 ms per keyframe; these give 0.089 m at 1.9 ms.
    isam2.relinearize_skip = 1;
    isam2.relinearize_thresholds['x'] =
        (VecX(6) << 0.005, 0.005, 0.005, 0.05, 0.05, 0.05).finished();
    isam2.relinearize_thresholds['v'] = VecX::Constant(3, 0.1);
    isam2.relinearize_thresholds['b'] =
        (VecX(6) << 0.005, 0.005, 0.005, 0.05, 0.05, 0.05).finished();
    // The largest of n reprojection errors of a good landmark often exceeds 3 sigma.
    triangulation.max_reprojection_error = 5.0 / focal_length;
  }
  ImuParams imu;
  /// A reading held longer than max_imu_gap_s after its sample (an IMU gap the reader
  /// bridged; the reader's dataset.max_imu_gap_s) is no measurement of the motion in the gap:
  /// its error is how much the motion changes. gap_*_sigma [rad/s, m/s^2] scale that error
  /// (see Estimator::integrateUntil), so that a gap's factor has the covariance the gap
  /// implies: over a gap of T the rotation and velocity errors reach about sigma T / sqrt(2).
  double max_imu_gap_s = 0.025;
  double gap_gyro_sigma = 0.5;
  double gap_accel_sigma = 2.0;
  Pose3 T_b_c;                  ///< camera-IMU extrinsic (camera to body)
  double pixel_sigma = 1.0;     ///< [px]
  double focal_length = 450.0;  ///< [px], converts pixel noise to normalised units
  TriangulationOptions triangulation;
  /// A landmark gets a structureless factor once it is seen from this many keyframes.
  int min_observations = 2;
  /// The least parallax of a landmark seen from exactly two keyframes [deg] (at least
  /// triangulation.min_parallax_deg): a two-view point of little parallax is poorly
  /// triangulated and its linearisation overconfident (on the simulated Monte Carlo, the
  /// first keyframe's NEES read 6.7 for 6 with 1 deg).
  double two_view_min_parallax_deg = 1.0;
  /// A landmark's factor uses at most its this many latest observations (0: all). Long
  /// tracks otherwise tie every keyframe they span into each update.
  int max_observations = 0;
  /// Track segments (0: off): once a landmark's factor spans this many keyframes it is kept
  /// as it is and never replaced again, and the landmark's later observations start a new
  /// factor (disjoint observations, so nothing is counted twice; what is lost is only that
  /// the segments see the same point). Each keyframe then touches only the keyframes of the
  /// open segments, instead of every keyframe a long track reaches back to. On MH_05 16
  /// takes the back-end median from 6.6 to 3.9 ms (the smoothed ATE 0.035 -> 0.019 m, the
  /// every-frame ATE 0.115 -> 0.121 m); tracks on the simulated scenario with 0.5 s
  /// keyframes are shorter than 16, so the Monte Carlo experiment is unchanged
  /// (docs/benchmarks.md, "Track segments").
  int segment_observations = 16;
  /// Extra iSAM2 steps (relinearise and solve, no new factors) after each keyframe's update:
  /// one Gauss-Newton step from the IMU prediction can leave the estimate short of the
  /// optimum its covariance describes.
  int extra_updates = 1;
  /// ... only while the warm-up (below) lasts; after it, one step per keyframe. Over 400
  /// simulated runs of 4 s the extra step takes the NEES at 0.5 s from 10.7 to 6.6 (6 if
  /// consistent); past the warm-up it no longer changes the consistency (50 runs of 80 s:
  /// 6.20 with it in the warm-up only, 6.21 at every keyframe), while on MH_05 it took the
  /// back-end median from 3.1 to 6.7 ms (docs/benchmarks.md, "The extra step after the
  /// warm-up").
  bool extra_updates_warmup_only = true;
  /// Relinearise the states of the newest this many keyframes at every update and extra
  /// step, whatever the thresholds (0: thresholds only). Their Delta is the largest and the
  /// new factors are linearised at them, so stale points there make the estimate
  /// overconfident: on the simulated Monte Carlo (50 runs, before the warm-up) 2 gave an
  /// average NEES of 6.18 with every keyframe time inside the region (6.21 and 160 of 161
  /// with 0), at about twice the back-end time (docs/benchmarks.md, "Relinearising the
  /// newest keyframes"). The warm-up below does the same for the first keyframes only.
  int relinearize_newest = 0;
  /// Warm-up (0: off): while the estimator holds at most this many keyframes, every state
  /// (whose Delta is not zero) is relinearised at every update and extra step (the graph is
  /// small, so a full relinearisation is cheap). It counts the keyframes since the
  /// estimator started, so a bounded-memory restart does not begin another one. The first
  /// keyframes are the most uncertain and their factors the most nonlinear, and
  /// relinearising them only past the thresholds left the first seconds overconfident: over
  /// 400 simulated runs of 4 s the NEES at 0.5-2 s reads 6.64, 6.35, 6.32, 6.16 with 10
  /// against 6.86, 6.75, 6.57, 6.42 with 0 (6 if consistent), for 10% more back-end
  /// instructions on the simulated sequence and 2% on MH_05 (docs/benchmarks.md, "A
  /// warm-up").
  int warmup_keyframes = 10;
  /// One CombinedImuFactor per interval (the bias walks inside the interval and is
  /// correlated with the bias change), instead of an ImuFactor plus a BiasRandomWalkFactor
  /// that take the bias as constant between keyframes.
  bool combined_imu_factor = true;
  /// Bounded memory (0: keep every keyframe): when the graph holds this many keyframes, every
  /// state but the newest is marginalised into a Gaussian prior on the newest (its joint
  /// 15x15 marginal covariance) and the smoother restarts from it; the older keyframes keep
  /// their last estimates. Vision information that ties the newest state to older ones and
  /// has not reached the marginal is dropped with them.
  int max_keyframes = 0;
  Isam2Params isam2;
  /// Prior standard deviations on the first state: rotation [rad], position [m],
  /// velocity [m/s], gyro bias [rad/s], accelerometer bias [m/s^2].
  double prior_rotation_sigma = 1e-3;
  double prior_position_sigma = 1e-3;
  double prior_velocity_sigma = 0.05;
  double prior_gyro_bias_sigma = 0.01;
  double prior_accel_bias_sigma = 0.1;
};

struct VisualObservation {
  std::uint64_t landmark = 0;
  Vec2 xy = Vec2::Zero();  ///< normalised (undistorted) image coordinates
};

/// The body did not move between two keyframes (the caller knows, e.g. from a still image
/// and IMU): a zero-velocity update, a prior v_j = 0, and a relative pose T_i^-1 T_j = I.
/// At rest nothing else holds the state: the landmarks have no parallax, so their factors
/// are degenerate and constrain nothing, and a specific force a little off gravity fits a
/// constant acceleration at no cost (the position then runs away quadratically) as a gyro
/// bias error fits a rotation (which the next landmark triangulation finds inconsistent).
/// With both, the IMU factor between the two keyframes measures the biases instead.
struct AtRest {
  double velocity_sigma = 0.01;  ///< [m/s]
  double rotation_sigma = 1e-3;  ///< of the relative rotation [rad]
  double position_sigma = 0.005;  ///< of the relative position [m]
};

struct KeyframeEstimate {
  std::size_t index = 0;
  Timestamp t_ns = 0;
  Pose3 T_w_b;
  Vec3 v_w = Vec3::Zero();
  ImuBias bias;
  Mat6 pose_covariance = Mat6::Zero();  ///< marginal, tangent [dphi, dp] at the estimate
  Isam2Result update;
  double update_ms = 0.0;  ///< back-end time of this keyframe
  int vision_factors = 0;  ///< active structureless factors after the update
  /// Of the landmarks this keyframe observed that have a factor: how many were valid at the
  /// last linearisation and how many left out as outliers (reprojection error) by it.
  int vision_inliers = 0, vision_outliers = 0;
  /// Keyframes in the graph after the update (bounded by EstimatorParams::max_keyframes).
  std::size_t keyframes_in_graph = 0;
};

class Estimator {
 public:
  /// Starts at keyframe 0 at `t0_ns` with the prior state (x0, b0).
  Estimator(const EstimatorParams& params, Timestamp t0_ns, const NavState& x0, const ImuBias& b0);

  /// One IMU sample; timestamps must increase. A sample is held until the next one (or
  /// the next keyframe time).
  void addImu(const ImuSample& s);
  /// A keyframe at t_ns (after the last IMU sample up to it) with its observations.
  /// Throws InputError if t_ns does not follow the previous keyframe or no IMU covers it.
  /// `initial`: the initial value of the new state (e.g. from an initialisation window);
  /// without it the IMU prediction from the previous keyframe's estimate.
  /// `at_rest`: the body did not move since the previous keyframe (see AtRest).
  KeyframeEstimate addKeyframe(Timestamp t_ns, const std::vector<VisualObservation>& obs,
                               const std::optional<std::pair<NavState, ImuBias>>& initial = {},
                               const std::optional<AtRest>& at_rest = std::nullopt);
  /// The observations of keyframe 0 (made where the estimator starts); call before the
  /// second keyframe. A landmark gets its factor once a later keyframe sees it too.
  void observeFirst(const std::vector<VisualObservation>& obs);

  std::size_t numKeyframes() const { return keyframe_times_.size(); }
  /// Current (smoothed) estimate of keyframe i.
  KeyframeEstimate estimate(std::size_t i) const;
  const Isam2& solver() const { return *isam_; }
  /// Keyframes in the current graph (all of them unless EstimatorParams::max_keyframes).
  std::size_t keyframesInGraph() const { return keyframe_times_.size() - first_in_graph_; }
  /// How often the graph was marginalised down to its newest state (bounded memory).
  int marginalizations() const { return marginalizations_; }
  const KeyframeEstimate& first() const { return first_; }

 private:
  struct Landmark {
    std::vector<Key> poses;
    std::vector<Vec2> xy;
    std::optional<std::size_t> factor;
  };
  void integrateUntil(Timestamp t_ns);
  /// The state variables of keyframes newest, newest - 1, ... (relinearize_newest of them, or
  /// every one in the graph during the warm-up).
  std::vector<Key> newestStates(std::size_t newest, bool warm) const;
  /// Bounded memory: the newest state's joint marginal becomes the prior of a new graph.
  void marginalizeAllButNewest();

  EstimatorParams params_;
  std::unique_ptr<Isam2> isam_;
  PreintegratedImu pim_;
  std::optional<ImuSample> last_imu_;
  Timestamp integrated_until_ = 0;
  std::vector<Timestamp> keyframe_times_;
  std::map<std::uint64_t, Landmark> landmarks_;
  KeyframeEstimate first_;
  int active_vision_factors_ = 0;
  std::size_t first_in_graph_ = 0;  ///< keyframes before it were marginalised
  std::vector<KeyframeEstimate> marginalized_;  ///< their last estimates (no update record)
  int marginalizations_ = 0;
};

}  // namespace mvio
