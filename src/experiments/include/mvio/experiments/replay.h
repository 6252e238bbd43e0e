#pragma once
/// Replaying a recording's motion (`mvio simulate --replay`): an EuRoC / ASL folder whose
/// cam0 images are rendered at the recording's own frame times, from its ground-truth poses
/// (interpolated on the manifold) composed with its camera extrinsic T_BS, through its own
/// camera model (intrinsics and distortion), in a textured box room sized from the
/// trajectory's extent (sim::boxRoomAround); next to the recording's real IMU (copied byte
/// for byte) or synthetic readings along the ground truth with the stated noise. The source
/// needs imu0/data.csv, state_groundtruth_estimate0/data.csv, cam0/data.csv (frame times;
/// the images need not exist) and cam0/sensor.yaml; imu0/sensor.yaml is copied when present
/// (and needed for synthetic readings).
#include <cstdint>
#include <functional>
#include <string>

#include <mvio/geometry/pose3.h>
#include <mvio/sim/renderer.h>

namespace mvio {

enum class ReplayImu {
  kRecorded,   ///< the recording's imu0/data.csv, byte for byte: its noise, biases, timing
  kSynthetic,  ///< interval-consistent readings of the ground truth (interpolated), at the
               ///< recorded IMU's rate from the ground truth's first time, with white noise
               ///< and bias random walks of imu0/sensor.yaml, from the ground truth's first
               ///< bias
};
const char* toString(ReplayImu m);

struct ReplayOptions {
  ReplayImu imu = ReplayImu::kRecorded;
  std::uint64_t seed = 1;     ///< the scene's texture, the image noise, the synthetic IMU noise
  double render_noise = 2.0;  ///< Gaussian image noise [grey levels]
  /// Motion blur: each image is the mean of blur_samples renders at poses spread evenly
  /// over an exposure of this length centred on the frame time [ms] (0: none).
  double blur_exposure_ms = 0.0;
  int blur_samples = 5;
  /// Exposure changes: the grey levels are scaled by 1 + A sin(2 pi t / 8 s) (0: none).
  double exposure_variation = 0.0;
  int threads = 0;  ///< rendering threads (0: one per core)
};

struct ReplaySummary {
  std::size_t frames = 0;          ///< rendered (inside the ground truth's time span)
  std::size_t frames_outside = 0;  ///< of cam0/data.csv, outside that span: left out
  std::size_t imu_samples = 0;
  double duration_s = 0.0;  ///< first to last rendered frame
  double distance_m = 0.0;  ///< travelled by the body over the ground truth
  sim::SceneParams room;
  double seconds = 0.0;  ///< wall time
};

/// Writes the replay of `source` into `out` (a folder that must not exist, or be empty):
/// out/mav0/{imu0, cam0, state_groundtruth_estimate0} and out/replay.yaml (what was
/// replayed, how, the room). Written into a temporary folder beside `out` and renamed into
/// place, so `out` is whole or absent. Deterministic for a seed, whatever the thread count.
/// InputError for a missing or malformed file, a ground truth that covers no frame, a
/// calibration that cannot be read. `progress(done, total)` is called after each frame.
ReplaySummary writeReplay(const std::string& source, const std::string& out,
                          const ReplayOptions& options,
                          const std::function<void(std::size_t, std::size_t)>& progress = {});

}  // namespace mvio
