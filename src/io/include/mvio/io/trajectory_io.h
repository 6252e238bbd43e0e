#pragma once
/// Trajectory files: estimated or ground-truth body poses over time (see docs/conventions.md,
/// "Trajectory files").
///
/// - TUM: `t tx ty tz qx qy qz qw`, t in seconds, whitespace separated, `#` comments. The
///   timestamp is written with 9 decimals and read back from its decimal digits, so
///   nanoseconds survive a round trip exactly.
/// - mvio full state (CSV): t [ns], p xyz, q wxyz, v xyz, b_g xyz, b_a xyz (the EuRoC
///   ground-truth layout, 17 columns), optionally followed by the 21 upper-triangle entries
///   `cov_00, cov_01, ..., cov_55` (row by row) of the 6x6 pose covariance (38 columns).
/// - TUM-VI mocap (CSV): t [ns], p xyz, q wxyz (8 columns).
/// - EuRoC state_groundtruth_estimate0 (CSV, 17 columns, read by readEurocGroundTruth).
///
/// Every reader refuses malformed rows, non-finite values, quaternions whose norm is not 1
/// (to 1e-3; they are then normalised), timestamps that do not strictly increase and files
/// without a pose, with an InputError naming the file, the line and the field.
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <mvio/core/time.h>
#include <mvio/core/types.h>
#include <mvio/geometry/pose3.h>
#include <mvio/imu/imu_types.h>

namespace mvio {

/// One estimated (or true) state of the body at time t_ns.
struct TrajectoryState {
  Timestamp t_ns = 0;
  Pose3 T_w_b;
  /// Whether v_w and bias carry values (full-state files, the estimator); false for pose-only
  /// sources (TUM, mocap), where they are zero.
  bool has_velocity_bias = false;
  Vec3 v_w = Vec3::Zero();
  ImuBias bias;
  /// Marginal covariance of the pose, tangent [dphi, dp] at T_w_b with the right perturbation
  /// of docs/conventions.md (R Exp(dphi), p + R dp): units rad^2, rad m, m^2.
  std::optional<Mat6> pose_covariance;
};

using Trajectory = std::vector<TrajectoryState>;

enum class TrajectoryFormat {
  kTum,               ///< t[s] tx ty tz qx qy qz qw, whitespace separated
  kEurocGroundTruth,  ///< EuRoC state_groundtruth_estimate0/data.csv (17 columns)
  kTumViMocap,        ///< TUM-VI mocap0 / groundtruth data.csv (8 columns, ns, q wxyz)
  kMvioFullState,     ///< 17 columns as EuRoC, or 38 with the pose covariance
};

/// "TUM", "EuRoC ground truth", "TUM-VI mocap", "mvio full state".
std::string_view formatName(TrajectoryFormat format);

/// The column names of the covariance block: cov_RC for 0 <= R <= C < 6, row by row (21).
/// Indices 0-2 are dphi [rad], 3-5 dp [m].
const std::vector<std::string>& covarianceColumnNames();

/// TUM trajectory: one line per state, `t tx ty tz qx qy qz qw` with t in seconds written
/// with 9 decimals, the other values with 17 significant digits. Velocity, bias and
/// covariance are not written. Written whole or not at all.
void writeTumTrajectory(const std::string& path, const Trajectory& states);

/// Reads a TUM trajectory. Timestamps are parsed from their decimal digits (digits beyond
/// the ninth decimal are rounded to the nearest ns); a timestamp in exponent notation goes
/// through double (exact to about 100 ns at Unix-epoch times). Fields are separated by
/// spaces or tabs; `#` starts a comment line.
Trajectory readTumTrajectory(const std::string& path);

/// mvio full-state CSV with a header line. The covariance columns are written when every
/// state carries a pose covariance (none of them otherwise; a trajectory where only some do
/// is a programming error: InvariantError). States without velocity and bias are written
/// with zeros there. Full double precision ({:.17g}).
void writeFullStateCsv(const std::string& path, const Trajectory& states);

/// Reads an mvio full-state CSV (17 or 38 columns, decided by the first data row; every row
/// must have the same count). has_velocity_bias is true for every state; the covariance,
/// when present, must be positive definite.
Trajectory readFullStateCsv(const std::string& path);

/// TUM-VI mocap0/data.csv or groundtruth/data.csv: t [ns], p xyz [m], q wxyz (8 columns).
Trajectory readTumViMocap(const std::string& path);

/// A trajectory read by readTrajectoryAuto, with what was detected.
struct DetectedTrajectory {
  TrajectoryFormat format = TrajectoryFormat::kTum;
  std::string description;  ///< e.g. "TUM trajectory (8 space-separated fields)"
  Trajectory states;
};

/// Reads any of the formats above, recognised by the first data row: comma-separated with 8
/// fields: TUM-VI mocap; with 17: EuRoC ground truth, or mvio full state when the header
/// comment says so (same layout); with 38: mvio full state with covariance; whitespace-
/// separated with 8 fields: TUM. InputError at the first data row saying what was found and
/// what each format expects when none matches.
DetectedTrajectory readTrajectoryAuto(const std::string& path);

}  // namespace mvio
