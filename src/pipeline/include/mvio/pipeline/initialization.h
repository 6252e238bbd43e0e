#pragma once
/// Initialisation of the visual-inertial state (the estimator needs gravity's direction, the
/// velocity, the scale and the biases before it can run):
/// - staticInitialize: at rest, the mean accelerometer reading is the reaction to gravity
///   (its direction gives roll and pitch) and the mean gyro reading is the gyro bias.
/// - alignVisualInertial: in flight, from a short window of keyframes with tracked features.
///   Rotations come from the gyro; with them, positions are linear in the first velocity and
///   gravity (p_k = v_0 T_k + g T_k^2 / 2 + dp_0k, Knowl 4), and each observation's bearing
///   constraint is linear in those and in its landmark, so one linear least-squares problem
///   (landmarks eliminated by Schur complement) gives velocity, gravity and metric scale at
///   once. Gravity's magnitude is then imposed, and a batch Gauss-Newton over the window's
///   full states (IMU factors, bias random walks, structureless vision factors) refines
///   everything, the gyro and accelerometer biases included.
#include <optional>
#include <string>
#include <vector>

#include <mvio/imu/imu_params.h>
#include <mvio/imu/imu_types.h>
#include <mvio/imu/preintegration.h>
#include <mvio/pipeline/estimator.h>

namespace mvio {

/// Integrates held IMU readings over [t_a, t_b] into *pim: each sample is held until the
/// next (as the estimator does). False if no sample is at or before t_a.
bool integrateHeld(PreintegratedImu* pim, const std::vector<ImuSample>& imu, Timestamp t_a,
                   Timestamp t_b);

struct StaticInitParams {
  double window_s = 1.0;  ///< IMU window that must be at rest [s]
  /// Per-axis standard deviations at rest: loose, because a multicopter on the ground with
  /// its rotors turning vibrates (EuRoC V1_01's first seconds: 0.08 rad/s and 1.1 m/s^2);
  /// the mean over the window is what is used. The pipeline also requires the image to be
  /// still (PipelineParams::static_max_flow_px).
  double max_gyro_std = 0.2;       ///< [rad/s]
  double max_accel_std = 2.0;      ///< [m/s^2]
  double max_mean_gyro = 0.2;      ///< |mean gyro|: the gyro bias must be below this [rad/s]
  double max_gravity_error = 0.5;  ///< | |mean accel| - |g| | [m/s^2]
};

struct InitialState {
  Timestamp t_ns = 0;
  NavState x;  ///< gravity along -z; yaw chosen (0 for a static start), position 0
  ImuBias bias;
  std::string method;  ///< "static" or "visual-inertial"
  std::string report;  ///< a line on what was estimated
};

/// The state at the last sample of `imu` if the last window_s of it is at rest; nullopt
/// otherwise, with the reason in *why.
std::optional<InitialState> staticInitialize(const std::vector<ImuSample>& imu,
                                             const ImuParams& params,
                                             const StaticInitParams& options = {},
                                             std::string* why = nullptr);

struct AlignmentParams {
  int min_landmarks = 25;            ///< landmarks seen in 3 or more keyframes
  double min_parallax_deg = 2.0;     ///< for a landmark to enter the linear problem
  double max_gravity_error = 0.15;   ///< relative error of |g| from the linear solve
  double max_reprojection_px = 3.0;  ///< median reprojection error after refinement [px]
  int refinement_iterations = 20;
  /// Linear solve + refinement passes, each with the gyro bias of the previous refinement.
  int max_passes = 4;
};

struct WindowKeyframe {
  Timestamp t_ns = 0;
  std::vector<VisualObservation> observations;  ///< normalised xy, landmark = track id
};

struct AlignmentResult {
  bool ok = false;
  std::string why;                      ///< the reason when !ok, else a summary
  std::vector<NavState> states;         ///< one per window keyframe, gravity along -z
  std::vector<ImuBias> biases;          ///< one per window keyframe
  double gravity_error = 0.0;           ///< | |g_linear| / |g| - 1 | of the linear solve
  int landmarks = 0;                    ///< used in the linear problem
  double median_reprojection_px = 0.0;  ///< after refinement
};

/// Visual-inertial alignment of a window of keyframes (at least 4, strictly increasing
/// times, IMU covering them). `params.imu`, `params.T_b_c`, `params.pixel_sigma`,
/// `params.focal_length` and `params.triangulation` are used.
AlignmentResult alignVisualInertial(const std::vector<WindowKeyframe>& window,
                                    const std::vector<ImuSample>& imu,
                                    const EstimatorParams& params,
                                    const AlignmentParams& options = {});

}  // namespace mvio
