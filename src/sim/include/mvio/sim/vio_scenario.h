#pragma once
/// The paper's simulation scenario (Knowl 10): a 3D sinusoidal circular trajectory, IMU at
/// 200 Hz with the paper's noise and bias random walks, landmarks on the walls and floor of
/// a round room, and a forward-looking 752x480 pinhole camera at 20 Hz with 1-pixel noise.
/// Seeded and deterministic.
#include <cstdint>
#include <memory>
#include <vector>

#include <mvio/sim/imu_simulator.h>
#include <mvio/sim/trajectory.h>

namespace mvio::sim {

struct Observation {
  /// Feature track id, as a front-end would give it: a landmark keeps its track while it
  /// stays in view from frame to frame and gets a new one when it comes back into view
  /// (no loop closure, as in visual-inertial odometry).
  std::uint64_t track = 0;
  std::uint64_t landmark = 0;  ///< the true landmark (for evaluation)
  Vec2 uv = Vec2::Zero();      ///< pixel, with noise
  Vec2 xy = Vec2::Zero();      ///< normalised image coordinates (uv - c) / f, with noise
};

struct CameraFrame {
  Timestamp t_ns = 0;
  std::vector<Observation> observations;
};

struct VioScenarioParams {
  CircleParams trajectory;  ///< defaults give about 120 m in 80 s (radius 5 m)
  /// If set, the body's motion instead of the circle of `trajectory` (e.g. a static start or
  /// pure rotation, trajectory.h); it must stay inside the room. The IMU readings, frames and
  /// truth all come from it.
  std::shared_ptr<const Trajectory> custom_trajectory;
  double duration_s = 80.0;
  double imu_rate_hz = 200.0;
  /// Interval-consistent readings by default: with instantaneous ones the held-reading
  /// discretisation alone leaves a residual of up to 0.3 sigma per 0.5 s interval at 200 Hz
  /// (rotation), a systematic error that a consistency test would charge to the estimator.
  ImuReading imu_reading = ImuReading::kIntervalConsistent;
  double camera_rate_hz = 20.0;
  ImuParams imu = ImuParams::paperSimulation();
  ImuBias initial_bias = ImuBias(Vec3(0.002, -0.003, 0.001), Vec3(0.05, -0.04, 0.03));
  int num_landmarks = 600;
  double room_radius = 10.0;  ///< landmarks on a wall at this radius [m], and the floor
  double pixel_sigma = 1.0;   ///< [px]
  int width = 752, height = 480;
  double focal = 450.0, cx = 376.0, cy = 240.0;
  std::uint64_t seed = 1;           ///< sensor noise (IMU and pixels)
  std::uint64_t landmark_seed = 1;  ///< the scene (Monte Carlo runs share it)
};

struct VioScenario {
  VioScenarioParams params;
  std::shared_ptr<const Trajectory> trajectory;  ///< never null
  SimulatedImu imu;
  std::vector<CameraFrame> frames;
  std::vector<Vec3> landmarks;
  Pose3 T_b_c;  ///< camera z along body x (forward), camera x along body -y, y along -z

  /// True state at a time [ns since the start].
  NavState truth(Timestamp t_ns) const { return trajectory->at(nsToSeconds(t_ns)).state; }
  /// True bias at a time (the bias of the last IMU sample at or before it).
  ImuBias trueBias(Timestamp t_ns) const;
  double distanceTravelled() const;
};

VioScenario makeVioScenario(const VioScenarioParams& params);

}  // namespace mvio::sim
