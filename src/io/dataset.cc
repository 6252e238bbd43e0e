#include <mvio/io/dataset.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <system_error>

#include <fmt/format.h>

#include <mvio/core/error.h>
#include <mvio/io/csv.h>
#include <mvio/io/trajectory_io.h>

#include "yaml_file.h"

namespace mvio {
namespace fs = std::filesystem;
using detail::lineOf;

const char* toString(ImuGapPolicy p) {
  switch (p) {
    case ImuGapPolicy::kRefuse:
      return "refuse";
    case ImuGapPolicy::kBridge:
      return "bridge";
  }
  return "?";
}

ImuGapPolicy imuGapPolicyFromString(const std::string& s) {
  if (s == "refuse") return ImuGapPolicy::kRefuse;
  if (s == "bridge") return ImuGapPolicy::kBridge;
  throw InputError("imu_gap_policy", 0, "", fmt::format("'{}' is not one of refuse, bridge", s));
}

double Dataset::durationSeconds() const {
  return imu.empty() ? 0.0 : nsToSeconds(imu.back().t_ns - imu.front().t_ns);
}

std::unique_ptr<CameraModel> CameraCalibration::makeModel() const {
  const auto& d = distortion_coefficients;
  if (distortion == "radial-tangential" || distortion == "radtan") {
    return std::make_unique<PinholeRadtan>(
        width, height, PinholeRadtan::Intrinsics{fx, fy, cx, cy, d[0], d[1], d[2], d[3]});
  }
  return std::make_unique<Equidistant>(
      width, height, Equidistant::Intrinsics{fx, fy, cx, cy, d[0], d[1], d[2], d[3]});
}

namespace {

Pose3 poseFromMatrix(const Mat4& T) {
  return Pose3(SO3::projected(T.topLeftCorner<3, 3>()), T.topRightCorner<3, 1>());
}

/// Checks and fills the parts common to both calibration formats.
void finishCalibration(const std::string& path, const YAML::Node& node, CameraCalibration* c,
                       const std::string& coeff_key) {
  c->source = path;
  c->model = detail::requireString(path, node, "camera_model");
  if (c->model != "pinhole") {
    throw InputError(path, lineOf(node["camera_model"]), "camera_model",
                     fmt::format("'{}' is not supported (pinhole only)", c->model));
  }
  c->distortion = detail::requireString(path, node, "distortion_model");
  if (c->distortion == "radtan") c->distortion = "radial-tangential";
  if (c->distortion != "radial-tangential" && c->distortion != "equidistant") {
    throw InputError(
        path, lineOf(node["distortion_model"]), "distortion_model",
        fmt::format("'{}' is not one of radial-tangential (radtan), equidistant", c->distortion));
  }
  const auto res = detail::requireNumbers(path, node, "resolution", 2);
  if (!(res[0] >= 16 && res[1] >= 16 && res[0] <= 20000 && res[1] <= 20000) ||
      res[0] != std::floor(res[0]) || res[1] != std::floor(res[1])) {
    throw InputError(path, lineOf(node["resolution"]), "resolution",
                     fmt::format("{} x {} is not a plausible image size", res[0], res[1]));
  }
  c->width = static_cast<int>(res[0]);
  c->height = static_cast<int>(res[1]);
  const auto k = detail::requireNumbers(path, node, "intrinsics", 4);
  c->fx = k[0];
  c->fy = k[1];
  c->cx = k[2];
  c->cy = k[3];
  if (c->fx <= 0 || c->fy <= 0) {
    throw InputError(path, lineOf(node["intrinsics"]), "intrinsics",
                     "focal lengths must be positive (fu, fv, cu, cv)");
  }
  if (c->cx < 0 || c->cy < 0 || c->cx > c->width || c->cy > c->height) {
    throw InputError(path, lineOf(node["intrinsics"]), "intrinsics",
                     fmt::format("principal point ({}, {}) is outside the {} x {} image", c->cx,
                                 c->cy, c->width, c->height));
  }
  c->distortion_coefficients = detail::requireNumbers(path, node, coeff_key, 4);
}

/// The first existing path among candidates, or empty.
std::string firstExisting(const std::vector<fs::path>& candidates, bool folder = false) {
  for (const auto& p : candidates) {
    if (folder ? fs::is_directory(p) : fs::is_regular_file(p)) return p.string();
  }
  return {};
}

/// The first (by name) YAML file in root, root/calib, root/dso or ../dso whose name contains
/// `part` and, if given, not `exclude`; empty if none.
std::string findCalibrationYaml(const fs::path& root, const std::string& part,
                                const std::string& exclude) {
  const std::vector<fs::path> dirs = {root, root / "calib", root / "dso",
                                      root.parent_path() / "dso"};
  for (const fs::path& dir : dirs) {
    if (!fs::is_directory(dir)) continue;
    std::vector<fs::path> found;
    for (const auto& e : fs::directory_iterator(dir)) {
      const std::string name = e.path().filename().string();
      if (e.is_regular_file() && (name.ends_with(".yaml") || name.ends_with(".yml")) &&
          name.find(part) != std::string::npos &&
          (exclude.empty() || name.find(exclude) == std::string::npos)) {
        found.push_back(e.path());
      }
    }
    std::sort(found.begin(), found.end());
    if (!found.empty()) return found.front().string();
  }
  return {};
}

/// The line of the row with timestamp t in an IMU data.csv.
std::size_t lineOfTimestamp(const std::string& path, Timestamp t) {
  CsvReader csv(path, {"timestamp", "w_x", "w_y", "w_z", "a_x", "a_y", "a_z"});
  while (csv.next()) {
    if (csv.integer(0) == t) return csv.lineNumber();
  }
  return 0;
}

}  // namespace

CameraCalibration readEurocCameraYaml(const std::string& path) {
  const YAML::Node root = detail::loadYamlFile(path);
  CameraCalibration c;
  c.T_b_c = poseFromMatrix(detail::requireTransform(path, root, "T_BS"));
  finishCalibration(path, root, &c, "distortion_coefficients");
  if (root["rate_hz"]) {
    c.rate_hz = detail::requireDouble(path, root, "rate_hz");
    if (c.rate_hz <= 0)
      throw InputError(path, lineOf(root["rate_hz"]), "rate_hz", "must be positive");
  }
  return c;
}

CameraCalibration readKalibrCamchain(const std::string& path, const std::string& camera) {
  const YAML::Node root = detail::loadYamlFile(path);
  const YAML::Node cam = detail::require(path, root, camera);
  CameraCalibration c;
  // Kalibr's T_cam_imu maps IMU coordinates into the camera frame: T_c_b.
  c.T_b_c = poseFromMatrix(detail::requireTransform(path, cam, "T_cam_imu")).inverse();
  finishCalibration(path, cam, &c, "distortion_coeffs");
  return c;
}

std::vector<Timestamp> readEurocFrameTimes(const std::string& path) {
  CsvReader csv(path, {"timestamp", "filename"});
  std::vector<Timestamp> out;
  while (csv.next()) {
    const Timestamp t = csv.integer(0);
    if (!out.empty() && t <= out.back()) {
      csv.fail(0, fmt::format("timestamp {} {} (previous row {})", t,
                              t == out.back() ? "is duplicated" : "goes backwards", out.back()));
    }
    out.push_back(t);
  }
  if (out.empty()) throw InputError(path, 0, "", "no frames listed");
  return out;
}

std::vector<ImageEntry> readEurocImageList(const std::string& path,
                                           const std::string& image_folder) {
  CsvReader csv(path, {"timestamp", "filename"});
  std::vector<ImageEntry> out;
  while (csv.next()) {
    ImageEntry e;
    e.t_ns = csv.integer(0);
    if (!out.empty() && e.t_ns <= out.back().t_ns) {
      csv.fail(0, fmt::format("timestamp {} {} (previous row {})", e.t_ns,
                              e.t_ns == out.back().t_ns ? "is duplicated" : "goes backwards",
                              out.back().t_ns));
    }
    const std::string name = csv.text(1);
    if (name.empty()) csv.fail(1, "empty file name");
    const fs::path img = fs::path(image_folder) / name;
    // The error_code overload: a name the system refuses (too long, a loop of links) is bad
    // input, not a filesystem_error.
    std::error_code ec;
    if (!fs::is_regular_file(img, ec)) {
      const bool absent =
          !ec || ec == std::errc::no_such_file_or_directory || ec == std::errc::not_a_directory;
      csv.fail(1, absent ? fmt::format("image '{}' is listed but absent", img.string())
                         : fmt::format("image '{}' cannot be looked up: {}", img.string(),
                                       ec.message()));
    }
    e.path = img.string();
    out.push_back(std::move(e));
  }
  if (out.empty()) throw InputError(path, 0, "", "no images listed");
  return out;
}

Dataset openDataset(const std::string& root_in, const DatasetOptions& options) {
  fs::path root(root_in);
  if (!fs::exists(root)) throw InputError(root_in, 0, "", "no such dataset folder");
  if (!fs::is_directory(root)) throw InputError(root_in, 0, "", "not a folder");
  Dataset d;
  d.root = root_in;
  const fs::path base = fs::is_directory(root / "mav0") ? root / "mav0" : root;

  d.imu_path = firstExisting({base / "imu0" / "data.csv"});
  if (d.imu_path.empty()) {
    throw InputError((base / "imu0" / "data.csv").string(), 0, "",
                     "missing IMU file (expected the EuRoC / ASL layout: [mav0/]imu0/data.csv)");
  }
  d.imu = readEurocImu(d.imu_path);
  for (std::size_t k = 1; k < d.imu.size(); ++k) {
    const double dt = nsToSeconds(d.imu[k].t_ns - d.imu[k - 1].t_ns);
    if (dt <= options.max_imu_gap_s) continue;
    ImuGap g{d.imu[k - 1].t_ns, d.imu[k].t_ns, lineOfTimestamp(d.imu_path, d.imu[k].t_ns)};
    if (options.imu_gap_policy == ImuGapPolicy::kRefuse) {
      throw InputError(d.imu_path, g.line, "timestamp",
                       fmt::format("IMU gap of {:.3f} s between samples {} and {} (more than "
                                   "max_imu_gap_s = {} s; imu_gap_policy is refuse)",
                                   g.seconds(), g.from_ns, g.to_ns, options.max_imu_gap_s));
    }
    d.imu_gaps.push_back(g);
  }

  // IMU noise: EuRoC imu0/sensor.yaml, else a Kalibr IMU YAML.
  if (const std::string y = firstExisting({base / "imu0" / "sensor.yaml"}); !y.empty()) {
    d.imu_noise = readImuSensorYaml(y);
  } else if (const std::string k = findCalibrationYaml(root, "imu", "cam"); !k.empty()) {
    d.imu_noise = readImuSensorYaml(k);
  }

  // Camera.
  const std::string cam_csv = firstExisting({base / "cam0" / "data.csv"});
  if (!cam_csv.empty()) {
    d.images = readEurocImageList(cam_csv, (base / "cam0" / "data").string());
    if (const std::string y = firstExisting({base / "cam0" / "sensor.yaml"}); !y.empty()) {
      d.camera = readEurocCameraYaml(y);
    } else if (const std::string c = findCalibrationYaml(root, "cam", ""); !c.empty()) {
      d.camera = readKalibrCamchain(c);
    } else {
      throw InputError((base / "cam0" / "sensor.yaml").string(), 0, "",
                       "missing camera calibration (cam0/sensor.yaml or a Kalibr camchain YAML "
                       "in the dataset folder, calib/ or dso/)");
    }
  } else if (options.require_images) {
    throw InputError((base / "cam0" / "data.csv").string(), 0, "",
                     "missing camera image list (cam0/data.csv)");
  } else if (const std::string c = findCalibrationYaml(root, "cam", ""); !c.empty()) {
    d.camera = readKalibrCamchain(c);
  }

  // Ground truth: the EuRoC state estimate (pose, velocity, biases), else mocap poses.
  if (const std::string g = firstExisting({base / "state_groundtruth_estimate0" / "data.csv"});
      !g.empty()) {
    d.ground_truth_path = g;
    for (const GroundTruthState& x : readEurocGroundTruth(g)) {
      TrajectoryState s;
      s.t_ns = x.t_ns;
      s.T_w_b = x.T_w_b;
      s.has_velocity_bias = true;
      s.v_w = x.v_w;
      s.bias = x.bias;
      d.ground_truth.push_back(s);
    }
    d.ground_truth_has_velocity = true;
  } else if (const std::string m =
                 firstExisting({base / "mocap0" / "data.csv", base / "groundtruth" / "data.csv"});
             !m.empty()) {
    d.ground_truth_path = m;
    d.ground_truth = readTumViMocap(m);
  }
  d.format =
      (d.camera && d.camera->distortion == "equidistant") ||
              !firstExisting({base / "mocap0" / "data.csv", base / "groundtruth" / "data.csv"})
                   .empty()
          ? "tumvi"
          : "euroc";
  return d;
}

}  // namespace mvio
