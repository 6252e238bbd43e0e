#pragma once
/// The visual-inertial odometry pipeline on camera images: front-end (frontend/), keyframe
/// selection, initialisation (static start or visual-inertial alignment in flight), the
/// estimator (one iSAM2 update per keyframe) and, for every frame, the state propagated by
/// the IMU from the latest keyframe estimate. Tracking loss: the front-end re-detects; if
/// the camera gives nothing for `reinit_after_s`, the pipeline re-initialises and says so.
/// A re-initialisation continues in the same world frame: the new start's roll and pitch
/// (from gravity), velocity and biases are its own, its yaw and position those of the last
/// good keyframe estimate propagated by the IMU to it, so the run stays one trajectory.
/// Synchronous: feed IMU samples up to a frame's time, then the frame.
#include <deque>
#include <memory>
#include <optional>
#include <string>
#include <unordered_map>
#include <utility>
#include <vector>

#include <mvio/frontend/feature_tracker.h>
#include <mvio/pipeline/estimator.h>
#include <mvio/pipeline/initialization.h>

namespace mvio {

struct PipelineParams {
  EstimatorParams estimator;  ///< with the camera's T_b_c, focal length and the IMU noise
  frontend::FrontendParams frontend;
  /// Keyframes: a new one when the median rotation-compensated parallax of the features
  /// shared with the last keyframe reaches keyframe_parallax_px (and keyframe_min_interval_s
  /// has passed), when fewer than keyframe_min_shared of its features are still tracked, or
  /// after keyframe_max_interval_s.
  double keyframe_parallax_px = 12.0;
  double keyframe_min_interval_s = 0.08;
  double keyframe_max_interval_s = 0.5;
  double keyframe_min_shared = 0.6;  ///< fraction of the last keyframe's features
  /// Initialisation in flight: a window of init_keyframes keyframes at least
  /// init_keyframe_interval_s apart.
  int init_keyframes = 8;
  /// The alignment is accepted when the attempt with one keyframe fewer agrees: gravity
  /// within init_agreement_deg and the first velocity within init_agreement_velocity (a
  /// fraction of its magnitude, at least of 0.5 m/s); else the window grows, up to
  /// init_max_keyframes, then slides. init_agreement_deg <= 0 accepts the first alignment.
  double init_agreement_deg = 0.5;
  double init_agreement_velocity = 0.05;
  int init_max_keyframes = 20;
  double init_keyframe_interval_s = 0.2;
  bool allow_static_init = true;
  /// A static start also needs a still image: the median feature motion between consecutive
  /// frames below this over the static window [px].
  double static_max_flow_px = 0.5;
  StaticInitParams static_init;
  /// Zero-velocity updates (estimator.h, AtRest): a keyframe after an interval at rest gets a
  /// prior v = 0 of this standard deviation [m/s] and a relative pose I to the previous
  /// keyframe (rotation sigma static_max_flow_px / focal length, position sigma this times
  /// the interval); 0 turns them off. At rest: every frame since the last keyframe still,
  /// as for a static start, the features within static_max_flow_px of where they were at
  /// the last keyframe, and the interval's IMU passing static_init's test.
  double zero_velocity_sigma = 0.01;
  /// ... and only when the IMU prediction of the keyframe's speed is below this [m/s]: a
  /// still image from a body the estimate has moving (a camera that repeats its last
  /// image, a featureless view straight ahead) is not taken for rest.
  double zero_velocity_max_speed = 0.2;
  AlignmentParams alignment;
  /// Prior standard deviations on the first state after initialisation.
  double init_rotation_sigma = 0.02;    ///< [rad] (roll and pitch from the initialisation)
  double init_velocity_sigma = 0.3;     ///< [m/s]
  double init_gyro_bias_sigma = 0.005;  ///< [rad/s]
  double init_accel_bias_sigma = 0.1;   ///< [m/s^2]
  double reinit_after_s = 2.0;  ///< without enough tracked features for this long: re-initialise
  /// Divergence guards, checked at every keyframe: an estimate beyond any of these (or not
  /// finite) is reported ("re-initialising: diverged: ...") and the pipeline re-initialises.
  double max_speed = 50.0;       ///< [m/s]
  double max_gyro_bias = 0.5;    ///< [rad/s] per axis
  double max_accel_bias = 3.0;   ///< [m/s^2] per axis
  /// ... or when, at two keyframes in a row, more than this fraction of the landmarks the
  /// keyframe sees (at least 20) are outliers at their factors' last linearisation (the IMU
  /// prediction of the new state, or its estimate once relinearised): the IMU has pulled the
  /// state away from what the camera sees (e.g. a bias that jumped).
  double max_vision_outlier_fraction = 0.5;
};

struct FrameOutput {
  Timestamp t_ns = 0;
  bool initialized = false;  ///< the estimator runs: `T_w_b`, `v_w`, `bias` hold values
  bool keyframe = false;
  Pose3 T_w_b;
  Vec3 v_w = Vec3::Zero();
  ImuBias bias;
  std::optional<Mat6> pose_covariance;  ///< keyframes only
  double frontend_ms = 0.0;
  double backend_ms = 0.0;  ///< keyframes (and initialisation) only
  int features = 0;
  int tracked = 0;
  std::vector<frontend::Feature> tracks;  ///< the front-end's features in this frame
  std::string event;  ///< "initialised ...", "tracking lost", "re-initialising ..." or empty
};

class VioPipeline {
 public:
  VioPipeline(const PipelineParams& params, std::shared_ptr<const CameraModel> camera);
  ~VioPipeline();

  /// IMU samples must increase in time and come before the frames they precede.
  void addImu(const ImuSample& s);
  FrameOutput addFrame(Timestamp t_ns, const GrayImage& image);

  bool initialized() const { return estimator_ != nullptr; }
  /// The final (smoothed) estimate of every keyframe of the run, in one world frame: those
  /// of earlier segments (before a re-initialisation; up to the last good one) as they were
  /// when the segment ended, then the current estimator's.
  std::vector<KeyframeEstimate> keyframes() const;
  int reinitializations() const { return reinitializations_; }

 private:
  struct PendingKeyframe {
    Timestamp t_ns;
    std::vector<VisualObservation> obs;
    std::vector<frontend::Feature> features;
  };
  /// `since_kf`: the IMU preintegrated from the last keyframe to this frame.
  bool isKeyframe(const frontend::FrameResult& f, const PreintegratedImu& since_kf) const;
  /// Gives the estimator the IMU samples after fed_until_ up to `until`.
  void feedImu(Timestamp until);
  bool tryInitialize(Timestamp t_ns, FrameOutput* out);
  void startEstimator(const std::vector<PendingKeyframe>& window,
                      const std::vector<NavState>& states, const std::vector<ImuBias>& biases,
                      FrameOutput* out);
  void reset(const std::string& why, FrameOutput* out);
  /// Why the estimate has diverged (beyond a guard), or empty.
  std::string divergence(const KeyframeEstimate& e);
  PreintegratedImu integrate(Timestamp from, Timestamp to, const ImuBias& bias) const;
  static std::vector<VisualObservation> observations(const frontend::FrameResult& f);

  PipelineParams params_;
  std::shared_ptr<const CameraModel> camera_;
  frontend::FeatureTracker tracker_;
  std::vector<ImuSample> imu_;
  Timestamp fed_until_ = 0;  ///< IMU given to the estimator up to here
  std::optional<Timestamp> last_frame_;
  std::unique_ptr<Estimator> estimator_;
  std::vector<PendingKeyframe> window_;  ///< initialisation window
  PendingKeyframe last_keyframe_;
  KeyframeEstimate last_estimate_;
  Timestamp lost_since_ = -1;
  std::unordered_map<std::uint64_t, Vec2> prev_uv_;  ///< last frame's features
  std::vector<std::pair<Timestamp, double>> flow_;   ///< median flow per frame [px]
  /// The frames in [from, to] if each one's median flow is within static_max_flow_px,
  /// nothing if one moved.
  std::optional<int> stillFrames(Timestamp from, Timestamp to) const;
  bool imageStill(Timestamp t_ns) const;
  /// Whether the body was at rest from the last keyframe to frame `f`: every frame since
  /// still (median flow within static_max_flow_px), the median feature displacement from the
  /// last keyframe too, and the interval's IMU at rest by the static start's test.
  bool atRest(const frontend::FrameResult& f) const;
  bool zero_velocity_ = false;  ///< the last keyframe had a zero-velocity update
  struct PrevAlignment {
    Timestamp first_t;
    Vec3 down;  ///< gravity direction in the first keyframe's body frame
    Vec3 v0;    ///< velocity of the first keyframe in its body frame
  };
  std::optional<PrevAlignment> prev_alignment_;
  int reinitializations_ = 0;
  int vision_rejected_keyframes_ = 0;  ///< consecutive keyframes over the outlier fraction
  /// The last keyframe estimate that passed the guards: a re-initialisation continues from
  /// it (propagated by the IMU) in the same world frame.
  std::optional<KeyframeEstimate> last_good_;
  std::vector<KeyframeEstimate> earlier_keyframes_;  ///< of the segments before a reset
  /// A re-initialisation's window states moved into the world frame of the run so far: the
  /// yaw about gravity and the translation that take its first state onto the last good
  /// estimate propagated by the IMU to that time.
  void continueWorldFrame(Timestamp t0_ns, std::vector<NavState>* states) const;
};

}  // namespace mvio
