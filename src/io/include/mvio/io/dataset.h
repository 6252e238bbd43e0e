#pragma once
/// Recordings on disk: the EuRoC / ASL folder layout and TUM-VI (its EuRoC-style export, or
/// the imu0 / groundtruth / calib layout with Kalibr YAML). Opening a dataset reads and
/// checks the IMU, the image list (every listed image must exist), the calibration and the
/// ground truth; images themselves are read one at a time with readGrayImage
/// (mvio/io/image_io.h), never all at once.
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <mvio/geometry/pose3.h>
#include <mvio/imu/imu_params.h>
#include <mvio/imu/imu_types.h>
#include <mvio/io/euroc.h>
#include <mvio/io/trajectory_io.h>
#include <mvio/vision/camera.h>

namespace mvio {

/// What to do when consecutive IMU samples are further apart than `max_imu_gap_s`.
enum class ImuGapPolicy {
  kRefuse,  ///< InputError naming the file and the line after the gap
  kBridge,  ///< keep going: the preintegration holds the last reading over the gap (its
            ///< covariance grows with the gap), and the gap is reported
};
const char* toString(ImuGapPolicy p);
ImuGapPolicy imuGapPolicyFromString(const std::string& s);  ///< InputError if unknown

struct DatasetOptions {
  ImuGapPolicy imu_gap_policy = ImuGapPolicy::kBridge;
  double max_imu_gap_s = 0.025;  ///< a gap is dt above this (5 samples at 200 Hz)
  bool require_images = false;   ///< InputError when the dataset has no camera
};

struct ImuGap {
  Timestamp from_ns = 0, to_ns = 0;  ///< the samples either side
  std::size_t line = 0;              ///< line of the sample after the gap
  double seconds() const { return nsToSeconds(to_ns - from_ns); }
};

/// Intrinsics, distortion and extrinsic of one camera, as read from the calibration.
struct CameraCalibration {
  std::string source;      ///< the file it came from
  std::string model;       ///< "pinhole"
  std::string distortion;  ///< "radial-tangential" or "equidistant"
  int width = 0, height = 0;
  double fx = 0, fy = 0, cx = 0, cy = 0;
  std::vector<double> distortion_coefficients;  ///< 4 values
  Pose3 T_b_c;                                  ///< camera to body (IMU)
  double rate_hz = 0.0;                         ///< 0 if not given
  std::unique_ptr<CameraModel> makeModel() const;
};

struct ImageEntry {
  Timestamp t_ns = 0;
  std::string path;  ///< absolute or relative to the working folder, ready to open
};

struct Dataset {
  std::string root;                    ///< the folder given
  std::string format;                  ///< "euroc" or "tumvi"
  std::string imu_path;                ///< the IMU data.csv
  std::vector<ImuSample> imu;          ///< strictly increasing timestamps
  std::vector<ImuGap> imu_gaps;        ///< gaps above DatasetOptions::max_imu_gap_s (bridged)
  std::optional<ImuParams> imu_noise;  ///< from imu0/sensor.yaml or Kalibr imu YAML
  std::optional<CameraCalibration> camera;
  std::vector<ImageEntry> images;          ///< strictly increasing timestamps
  std::string ground_truth_path;           ///< empty if none
  Trajectory ground_truth;                 ///< body (IMU) poses; with velocity and biases if EuRoC
  bool ground_truth_has_velocity = false;  ///< EuRoC state estimate: v and biases; mocap: pose only
  double durationSeconds() const;
};

/// Opens a recording folder: `root`, or `root/mav0`, holds imu0/ (and cam0/,
/// state_groundtruth_estimate0/, mocap0/ or groundtruth/); the calibration is cam0/sensor.yaml
/// or a Kalibr camchain YAML in root, root/calib or root/dso. InputError (file, line, field)
/// for a missing folder or file, a malformed row, a non-finite value, timestamps out of order
/// or duplicated, an image listed but absent, unreadable YAML or a missing key.
Dataset openDataset(const std::string& root, const DatasetOptions& options = {});

/// EuRoC cam0/sensor.yaml (T_BS, resolution, camera_model, intrinsics, distortion_model,
/// distortion_coefficients, rate_hz).
CameraCalibration readEurocCameraYaml(const std::string& path);
/// Kalibr camchain YAML (cam0: T_cam_imu, camera_model, intrinsics, distortion_model,
/// distortion_coeffs, resolution); `camera` names the entry.
CameraCalibration readKalibrCamchain(const std::string& path, const std::string& camera = "cam0");
/// The frame times of a cam0/data.csv (`timestamp [ns], filename`), strictly increasing;
/// the images need not exist (a recording's frame times, e.g. to render frames at them).
std::vector<Timestamp> readEurocFrameTimes(const std::string& path);

/// cam0/data.csv (`timestamp [ns], filename`); the images are looked up in `image_folder`.
std::vector<ImageEntry> readEurocImageList(const std::string& path,
                                           const std::string& image_folder);

}  // namespace mvio
