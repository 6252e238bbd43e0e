#pragma once
/// Trajectory evaluation against ground truth: association by time (with interpolation of
/// the ground truth), alignment (SE(3), Sim(3), position + yaw, none), the absolute
/// trajectory error, the relative pose error over travelled distance, yaw drift and the pose
/// NEES. Definitions: docs/conventions.md, "Trajectory evaluation".
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json_fwd.hpp>

#include <mvio/io/trajectory_io.h>

namespace mvio::eval {

/// How the estimate is aligned to the ground truth before the absolute errors.
enum class Alignment {
  kSe3,     ///< rotation + translation (Umeyama, positions)
  kSim3,    ///< rotation + translation + scale (Umeyama, positions)
  kPosYaw,  ///< translation + rotation about gravity (z): the 4 unobservable DoF of a VIO
  kNone,    ///< the estimate is taken as it is
};

/// "se3", "sim3", "posyaw", "none".
std::string_view alignmentName(Alignment alignment);
/// The inverse of alignmentName; nullopt for any other name.
std::optional<Alignment> parseAlignment(std::string_view name);

/// The paper's RPE lengths {10, 40, 90, 160, 250, 360} m and a set for short sequences
/// {1, 2, 5, 10} m.
const std::vector<double>& paperSegmentLengths();
const std::vector<double>& shortSegmentLengths();

/// The frame in which the pose NEES compares the estimate with the ground truth.
enum class NeesFrame {
  /// After the alignment of the ATE. An alignment fitted to the whole run spreads the error
  /// over it, also onto the first poses, whose covariance a VIO's prior on its first state
  /// makes nearly zero: their NEES then reads in the hundreds whatever the estimator.
  kAligned,
  /// Anchored at the first matched pose: the yaw about z and the translation that take the
  /// first estimated pose onto the first ground-truth pose (the 4 directions a VIO cannot
  /// observe, fixed where its prior fixes them); roll and pitch are left as errors.
  kFirstPose,
};
const char* neesFrameName(NeesFrame f);
std::optional<NeesFrame> parseNeesFrame(const std::string& s);  ///< "aligned" or "first"

struct EvalOptions {
  Alignment alignment = Alignment::kPosYaw;
  NeesFrame nees_frame = NeesFrame::kAligned;
  /// An estimate is matched only when the ground-truth samples around it are at most this far
  /// apart [s] (an estimate at a ground-truth time is always matched).
  double max_gap_s = 0.1;
  /// RPE segment lengths [m]; empty: chooseSegmentLengths(distance).
  std::vector<double> segment_lengths_m;
};

/// The transform that maps the estimate's world frame to the ground truth's:
/// x_gt = scale R x_est + t (scale 1 except for Sim(3)).
struct SimilarityTransform {
  Mat3 R = Mat3::Identity();
  Vec3 t = Vec3::Zero();
  double scale = 1.0;

  /// The pose T_w_b of the estimate in the ground-truth frame: (R R_w_b, scale R p + t).
  Pose3 apply(const Pose3& T) const;
  /// The inverse map, for ground truth into the estimate's frame.
  Pose3 applyInverse(const Pose3& T) const;
  double yawDeg() const;  ///< rotation of R about z [deg]
};

/// Ground-truth poses interpolated at the times of the estimate.
struct Association {
  std::vector<std::size_t> estimate_index;  ///< matched estimates, increasing
  std::vector<Pose3> ground_truth;          ///< the ground truth at their times
  std::size_t skipped_outside = 0;          ///< outside the ground truth's time span
  std::size_t skipped_gap = 0;              ///< between samples farther apart than max_gap
};

/// The pose between two samples at time t (a.t_ns <= t <= b.t_ns): position linear,
/// rotation R_a Exp(alpha Log(R_a^T R_b)) with alpha = (t - t_a) / (t_b - t_a).
Pose3 interpolatePose(const TrajectoryState& a, const TrajectoryState& b, Timestamp t);

/// Both trajectories must have strictly increasing timestamps (InputError otherwise).
Association associate(const Trajectory& estimate, const Trajectory& ground_truth, double max_gap_s);

/// Below this spread of the positions (RMS distance from their mean, horizontal for posyaw)
/// in either trajectory [m], the positions cannot fix the rotation of an se3 or posyaw
/// alignment (a near-static stretch: the direction between points a few centimetres apart
/// is their noise), and the rotation comes from the orientations instead.
inline constexpr double kMinAlignmentSpreadM = 0.5;

/// The alignment of `estimate` onto `ground_truth` (paired, same length >= 2) minimising the
/// sum of squared position errors. Where the positions spread less than
/// kMinAlignmentSpreadM, the rotation of se3 and posyaw is the mean of R_gt R_est^T over the
/// pairs (its yaw alone for posyaw), and the translation maps the mean positions onto each
/// other. InputError when it is undefined (Sim(3) on positions that do not spread).
SimilarityTransform alignTrajectories(Alignment alignment, const std::vector<Pose3>& estimate,
                                      const std::vector<Pose3>& ground_truth);

/// Automatic RPE lengths for a trajectory of `distance_m`: the paper's lengths that fit
/// (<= distance); if none does, the short ones that fit; if none does, {0.1, 0.25, 0.5} of
/// the distance. `source` (if non-null) gets "paper", "short" or "fraction".
std::vector<double> chooseSegmentLengths(double distance_m, std::string* source = nullptr);

struct ErrorStats {
  std::size_t count = 0;
  double rmse = 0.0, mean = 0.0, median = 0.0, max = 0.0;
};
ErrorStats computeStats(std::vector<double> values);

/// The relative pose errors of all segments of one length.
struct RpeResult {
  double length_m = 0.0;
  std::size_t count = 0;       ///< number of segments (0: the trajectory is too short)
  ErrorStats translation_m;    ///< |t(E)| [m]
  ErrorStats translation_pct;  ///< 100 |t(E)| / length
  ErrorStats rotation_deg;     ///< |Log(R(E))| [deg]
  ErrorStats yaw_deg;          ///< |yaw| of the rotation error in the world frame [deg]
};

/// 6-D pose NEES e^T P^-1 e, e = local(T_est, T_gt) = [Log(R_est^T R_gt), R_est^T (p_gt -
/// p_est)] with the ground truth mapped into the estimate's frame.
struct NeesResult {
  NeesFrame frame = NeesFrame::kAligned;
  std::size_t count = 0;    ///< poses with a (positive definite) covariance
  std::size_t skipped = 0;  ///< poses whose covariance is not positive definite
  double mean = 0.0;
  /// The 3-D NEES of the rotation and of the position blocks alone (3 when consistent): a
  /// constant offset between the ground truth's body frame and the IMU's (a degree is common
  /// in motion-capture ground truth) weighs on the rotation only.
  double rotation_mean = 0.0, position_mean = 0.0;
  double fraction_within_95 = 0.0;        ///< of the poses with lower_95 <= NEES <= upper_95
  double lower_95 = 0.0, upper_95 = 0.0;  ///< two-sided 95% bounds of chi-square(6)
};

/// The errors of one matched estimate after alignment.
struct PoseErrorSample {
  Timestamp t_ns = 0;
  double position_m = 0.0;
  double rotation_deg = 0.0;
  std::optional<double> nees;
};

struct EvalResult {
  Alignment alignment = Alignment::kPosYaw;
  SimilarityTransform transform;  ///< estimate frame -> ground-truth frame
  std::size_t num_estimates = 0, num_ground_truth = 0;
  std::size_t matched = 0, skipped_outside = 0, skipped_gap = 0;
  double max_gap_s = 0.0;
  double duration_s = 0.0;             ///< first to last matched estimate
  double distance_m = 0.0;             ///< travelled by the ground truth over the matched times
  ErrorStats ate_m;                    ///< |p_gt - p_est'| after alignment
  ErrorStats rotation_deg;             ///< |Log(R_est'^T R_gt)| after alignment [deg]
  std::string segment_lengths_source;  ///< "given", "paper", "short" or "fraction"
  std::vector<RpeResult> rpe;
  /// Mean over the RPE lengths with segments of (mean yaw error / length) [deg/m].
  std::optional<double> yaw_drift_deg_per_m;
  /// Signed yaw of R_gt R_est'^T at the last matched pose, the estimate re-anchored on the
  /// ground truth at the first matched pose (independent of the alignment) [deg].
  double final_yaw_error_deg = 0.0;
  std::optional<NeesResult> nees;  ///< when some matched estimates carry a covariance
  std::vector<PoseErrorSample> per_pose;
};

/// Evaluates `estimate` against `ground_truth` (each with strictly increasing timestamps).
/// InputError for bad options, unordered input, or fewer than 2 matched estimates.
EvalResult evaluate(const Trajectory& estimate, const Trajectory& ground_truth,
                    const EvalOptions& options = {});

/// Summary as JSON (keys: docs/conventions.md); per_pose is not included.
nlohmann::json toJson(const EvalResult& result);
/// A human-readable summary table.
std::string formatTable(const EvalResult& result);

}  // namespace mvio::eval
