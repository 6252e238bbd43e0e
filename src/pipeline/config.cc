#include <mvio/pipeline/config.h>

#include <cmath>
#include <fstream>
#include <functional>
#include <limits>
#include <map>
#include <set>

#include <fmt/format.h>
#include <yaml-cpp/yaml.h>

#include <mvio/core/assert.h>
#include <mvio/core/error.h>

namespace mvio {
namespace {

/// One parameter: where it lives in the YAML document, its unit and meaning, and how to read
/// and print it.
struct Param {
  std::string section, key, unit, doc;
  std::function<void(const std::string& file, const YAML::Node& node)> read;
  std::function<std::string()> print;
};

std::size_t lineOf(const YAML::Node& n) {
  return n.Mark().line >= 0 ? static_cast<std::size_t>(n.Mark().line + 1) : 0;
}

double readDouble(const std::string& file, const YAML::Node& n, const std::string& key) {
  if (!n.IsScalar()) throw InputError(file, lineOf(n), key, "expected a number");
  try {
    const double v = n.as<double>();
    if (!std::isfinite(v)) throw InputError(file, lineOf(n), key, "not a finite number");
    return v;
  } catch (const YAML::Exception&) {
    throw InputError(file, lineOf(n), key,
                     fmt::format("expected a number, got '{}'", n.as<std::string>()));
  }
}

std::string number(double v) { return fmt::format("{}", v); }

/// A section or parameter name. YAML allows a sequence or a map as a key (`? [a]: 1`), which
/// names nothing here; `field` is the section it is in ("" at the top).
std::string keyName(const std::string& file, const YAML::Node& key, const std::string& field) {
  if (!key.IsScalar()) {
    throw InputError(
        file, lineOf(key), field,
        key.IsNull() ? "empty key" : "expected a name as key, found a sequence or map");
  }
  return key.as<std::string>();
}

/// The per-component relinearisation thresholds of a variable type ('x' pose, 'v' velocity,
/// 'b' bias), created from the scalar threshold if absent.
VecX& thresholdsOf(Isam2Params& is, char type) {
  VecX& v = is.relinearize_thresholds[type];
  if (v.size() == 0) v = VecX::Constant(type == 'v' ? 3 : 6, is.relinearize_threshold);
  return v;
}

/// Builds the parameter table over a configuration (the functions capture `c`).
std::vector<Param> table(RunConfig& c) {
  std::vector<Param> t;
  const auto real = [&t](std::string section, std::string key, double* v, double lo, double hi,
                         std::string unit, std::string doc, bool lo_open = false) {
    Param p{section, key, unit, doc, nullptr, nullptr};
    const std::string name = section + "." + key;
    p.read = [v, lo, hi, lo_open, name](const std::string& file, const YAML::Node& n) {
      const double x = readDouble(file, n, name);
      if (x < lo || x > hi || (lo_open && x == lo)) {
        throw InputError(file, lineOf(n), name,
                         fmt::format("{} is outside the allowed range {}{}, {}]", x,
                                     lo_open ? "(" : "[", lo, hi));
      }
      *v = x;
    };
    p.print = [v] { return number(*v); };
    t.push_back(std::move(p));
  };
  const auto integer = [&t](std::string section, std::string key, int* v, int lo, int hi,
                            std::string unit, std::string doc) {
    Param p{section, key, unit, doc, nullptr, nullptr};
    const std::string name = section + "." + key;
    p.read = [v, lo, hi, name](const std::string& file, const YAML::Node& n) {
      int x = 0;
      try {
        if (!n.IsScalar()) throw YAML::Exception(n.Mark(), "");
        x = n.as<int>();
      } catch (const YAML::Exception&) {
        throw InputError(file, lineOf(n), name, "expected an integer");
      }
      if (x < lo || x > hi) {
        throw InputError(file, lineOf(n), name,
                         fmt::format("{} is outside the allowed range [{}, {}]", x, lo, hi));
      }
      *v = x;
    };
    p.print = [v] { return fmt::format("{}", *v); };
    t.push_back(std::move(p));
  };
  const auto flag = [&t](std::string section, std::string key, bool* v, std::string doc) {
    Param p{section, key, "", doc, nullptr, nullptr};
    const std::string name = section + "." + key;
    p.read = [v, name](const std::string& file, const YAML::Node& n) {
      try {
        if (!n.IsScalar()) throw YAML::Exception(n.Mark(), "");
        *v = n.as<bool>();
      } catch (const YAML::Exception&) {
        throw InputError(file, lineOf(n), name, "expected true or false");
      }
    };
    p.print = [v] { return *v ? "true" : "false"; };
    t.push_back(std::move(p));
  };

  EstimatorParams& e = c.estimator;
  ImuParams& imu = e.imu;
  real("imu", "gyroscope_noise_density", &imu.gyro_noise_density, 0, 1, "rad/s/sqrt(Hz)",
       "gyroscope white noise sigma_g (used when the dataset gives none)", true);
  real("imu", "accelerometer_noise_density", &imu.accel_noise_density, 0, 10, "m/s^2/sqrt(Hz)",
       "accelerometer white noise sigma_a", true);
  real("imu", "gyroscope_random_walk", &imu.gyro_random_walk, 0, 1, "rad/s^2/sqrt(Hz)",
       "gyroscope bias random walk sigma_bg", true);
  real("imu", "accelerometer_random_walk", &imu.accel_random_walk, 0, 10, "m/s^3/sqrt(Hz)",
       "accelerometer bias random walk sigma_ba", true);
  {
    Param p{"imu",   "gravity_z", "m/s^2", "gravity along world z (z up: negative)",
            nullptr, nullptr};
    p.read = [&imu](const std::string& file, const YAML::Node& n) {
      const double g = readDouble(file, n, "imu.gravity_z");
      if (std::abs(g) < 1.0 || std::abs(g) > 100.0) {
        throw InputError(file, lineOf(n), "imu.gravity_z",
                         fmt::format("{} m/s^2 is not a plausible gravity", g));
      }
      imu.gravity_w = Vec3(0.0, 0.0, g);
    };
    p.print = [&imu] { return number(imu.gravity_w.z()); };
    t.push_back(std::move(p));
  }
  flag("imu", "combined_factor", &e.combined_imu_factor,
       "one IMU factor with the bias random walk inside the interval (15x15 covariance) "
       "instead of an IMU factor plus a separate bias random-walk factor");
  flag("imu", "use_dataset_noise", &c.use_dataset_imu_noise,
       "take the noise densities from the dataset's sensor.yaml when it has one");
  real("imu", "accelerometer_noise_scale", &c.accel_noise_scale, 0, 1000, "",
       "recordings: the accelerometer white noise density used is this times the stated one "
       "(vibration in motion; 1: as stated)", true);
  real("imu", "accelerometer_random_walk_scale", &c.accel_random_walk_scale, 0, 1000, "",
       "recordings: the accelerometer bias random walk used is this times the stated one "
       "(1: as stated)", true);

  real("imu", "gap_gyro_sigma", &e.gap_gyro_sigma, 0, 100, "rad/s",
       "a reading held across an IMU gap: the scale of its error (the motion's change), which "
       "grows over the gap to about this times the gap's length / sqrt(2) in rotation");
  real("imu", "gap_accel_sigma", &e.gap_accel_sigma, 0, 1000, "m/s^2",
       "a reading held across an IMU gap: the scale of its error, which grows over the gap to "
       "about this times the gap's length / sqrt(2) in velocity");
  real("vision", "pixel_sigma", &e.pixel_sigma, 0, 100, "px",
       "standard deviation of a feature measurement", true);
  real("vision", "max_reprojection_error_px", &c.max_reprojection_error_px, 0, 1000, "px",
       "a landmark whose largest reprojection error exceeds this is left out", true);
  real("vision", "min_parallax_deg", &e.triangulation.min_parallax_deg, 0, 90, "deg",
       "smallest angle between the bearings of a landmark before it is used");
  real("vision", "two_view_min_parallax_deg", &e.two_view_min_parallax_deg, 0, 90, "deg",
       "the least parallax of a landmark seen from only two keyframes (two-view points of "
       "little parallax make the estimate overconfident)");
  real("vision", "max_landmark_distance", &e.triangulation.max_distance, 0, 1e6, "m",
       "landmarks farther than this from their first camera are left out", true);
  integer("vision", "min_observations", &e.min_observations, 2, 1000, "keyframes",
          "a landmark is used once it is seen from this many keyframes");
  integer("vision", "max_observations", &e.max_observations, 0, 100000, "keyframes",
          "a landmark's factor uses at most its this many latest observations (0: all)");
  integer("vision", "segment_observations", &e.segment_observations, 0, 100000, "keyframes",
          "a landmark's factor is kept unchanged once it spans this many keyframes, and its "
          "later observations start a new factor (0: one factor per landmark)");
  integer("vision", "triangulation_iterations", &e.triangulation.refinement_iterations, 0, 100, "",
          "Gauss-Newton refinements of each triangulated point");

  real("prior", "rotation_sigma", &e.prior_rotation_sigma, 0, 10, "rad",
       "prior on the first keyframe's rotation", true);
  real("prior", "position_sigma", &e.prior_position_sigma, 0, 1e3, "m",
       "prior on the first keyframe's position", true);
  real("prior", "velocity_sigma", &e.prior_velocity_sigma, 0, 1e3, "m/s",
       "prior on the first keyframe's velocity", true);
  real("prior", "gyro_bias_sigma", &e.prior_gyro_bias_sigma, 0, 10, "rad/s",
       "prior on the first gyroscope bias", true);
  real("prior", "accel_bias_sigma", &e.prior_accel_bias_sigma, 0, 100, "m/s^2",
       "prior on the first accelerometer bias", true);

  Isam2Params& is = e.isam2;
  integer("isam2", "relinearize_skip", &is.relinearize_skip, 1, 1000, "updates",
          "check for relinearisation every this many updates");
  integer("isam2", "max_keyframes", &e.max_keyframes, 0, 1000000, "keyframes",
          "bounded memory: at this many keyframes in the graph, marginalise all but the newest "
          "into a prior and restart the smoother from it (0: keep every keyframe)");
  integer("isam2", "extra_steps", &e.extra_updates, 0, 20, "",
          "extra relinearise-and-solve steps after each keyframe's update");
  flag("isam2", "extra_steps_warmup_only", &e.extra_updates_warmup_only,
       "the extra steps only during the warm-up (isam2.warmup_keyframes); after it, one step "
       "per keyframe");
  integer("isam2", "relinearize_newest", &e.relinearize_newest, 0, 1000, "keyframes",
          "relinearise the newest this many keyframes' states at every step, whatever the "
          "thresholds (0: thresholds only)");
  integer("isam2", "warmup_keyframes", &e.warmup_keyframes, 0, 1000000, "keyframes",
          "warm-up: relinearise every state at every step while the estimator holds at most "
          "this many keyframes (0: off)");
  flag("isam2", "enable_relinearization", &is.enable_relinearization,
       "relinearise variables whose update exceeds their threshold");
  // Per-type thresholds: [rotation x3, position x3] for poses, velocity x3, [gyro x3, accel x3]
  // for biases.
  const auto threshold = [&](const std::string& key, char type, int from, int n, double lo,
                             std::string unit, std::string doc) {
    Param p{"isam2", key, unit, doc, nullptr, nullptr};
    const std::string name = "isam2." + key;
    p.read = [&is, type, from, n, lo, name](const std::string& file, const YAML::Node& node) {
      const double x = readDouble(file, node, name);
      if (x < lo || x > 1e3) {
        throw InputError(file, lineOf(node), name,
                         fmt::format("{} is outside the allowed range [{}, 1000]", x, lo));
      }
      thresholdsOf(is, type).segment(from, n).setConstant(x);
    };
    p.print = [&is, type, from] { return number(thresholdsOf(is, type)(from)); };
    t.push_back(std::move(p));
  };
  threshold("relinearize_rotation", 'x', 0, 3, 0, "rad", "relinearisation threshold, rotation");
  threshold("relinearize_position", 'x', 3, 3, 0, "m", "relinearisation threshold, position");
  threshold("relinearize_velocity", 'v', 0, 3, 0, "m/s", "relinearisation threshold, velocity");
  threshold("relinearize_gyro_bias", 'b', 0, 3, 0, "rad/s",
            "relinearisation threshold, gyroscope bias");
  threshold("relinearize_accel_bias", 'b', 3, 3, 0, "m/s^2",
            "relinearisation threshold, accelerometer bias");
  real("isam2", "wildfire_threshold", &is.wildfire_threshold, 0, 1e3, "",
       "partial back-substitution: descend into a clique if its separator moved more");
  real("isam2", "pivot_tolerance", &is.pivot_tolerance, 0, 1e-3, "",
       "a Cholesky pivot below this fraction of its diagonal marks an unconstrained variable");

  {
    Param p{"dataset", "imu_gap_policy", "", "refuse or bridge IMU gaps longer than max_imu_gap_s",
            nullptr,   nullptr};
    p.read = [&c](const std::string& file, const YAML::Node& n) {
      if (!n.IsScalar())
        throw InputError(file, lineOf(n), "dataset.imu_gap_policy", "expected a string");
      try {
        c.dataset.imu_gap_policy = imuGapPolicyFromString(n.as<std::string>());
      } catch (const InputError&) {
        throw InputError(file, lineOf(n), "dataset.imu_gap_policy",
                         fmt::format("'{}' is not one of refuse, bridge", n.as<std::string>()));
      }
    };
    p.print = [&c] { return std::string(toString(c.dataset.imu_gap_policy)); };
    t.push_back(std::move(p));
  }
  real("dataset", "max_imu_gap_s", &c.dataset.max_imu_gap_s, 0, 60, "s",
       "consecutive IMU samples further apart than this are a gap", true);

  integer("keyframes", "every_frames", &c.keyframe_every_frames, 1, 1000, "frames",
          "simulated sequence with known association: a keyframe every this many frames");
  PipelineParams& pp = c.pipeline;
  real("keyframes", "parallax_px", &pp.keyframe_parallax_px, 0, 1000, "px",
       "a keyframe when the median rotation-compensated parallax reaches this");
  real("keyframes", "min_interval_s", &pp.keyframe_min_interval_s, 0, 10, "s",
       "least time between keyframes");
  real("keyframes", "max_interval_s", &pp.keyframe_max_interval_s, 0, 60, "s",
       "a keyframe at least this often", true);
  real("keyframes", "min_shared", &pp.keyframe_min_shared, 0, 1, "",
       "a keyframe when fewer than this fraction of the last one's features remain");
  real("keyframes", "zero_velocity_sigma", &pp.zero_velocity_sigma, 0, 10, "m/s",
       "a keyframe after an interval at rest (still image and IMU) gets a prior v = 0 of "
       "this standard deviation (0: none)");
  real("keyframes", "zero_velocity_max_speed", &pp.zero_velocity_max_speed, 0, 100, "m/s",
       "... only when the IMU-predicted speed is below this");

  frontend::FrontendParams& f = pp.frontend;
  integer("frontend", "max_features", &f.max_features, 10, 5000, "", "features kept per frame");
  integer("frontend", "grid_cols", &f.grid_cols, 1, 64, "cells", "detection grid columns");
  integer("frontend", "grid_rows", &f.grid_rows, 1, 64, "cells", "detection grid rows");
  real("frontend", "min_distance_px", &f.min_distance_px, 1, 500, "px",
       "least distance between features");
  real("frontend", "quality_level", &f.quality_level, 0, 0.99, "",
       "corner score relative to the best of its grid cell", true);
  real("frontend", "min_corner_score", &f.min_corner_score, 0, 1e6, "(grey/px)^2",
       "absolute floor of the corner score");
  real("frontend", "detect_below", &f.detect_below, 0, 1, "",
       "detect when fewer than this fraction of max_features are tracked");
  integer("frontend", "klt_window", &f.klt_window, 5, 101, "px", "KLT window side (odd)");
  integer("frontend", "pyramid_levels", &f.pyramid_levels, 0, 6, "", "KLT pyramid levels");
  real("frontend", "max_fb_error_px", &f.max_fb_error_px, 0, 100, "px", "forward-backward check",
       true);
  flag("frontend", "refine_to_reference", &f.refine_to_reference,
       "align each track to the patch where it started (removes KLT drift)");
  real("frontend", "ransac_threshold_px", &f.ransac_threshold_px, 0, 100, "px",
       "epipolar RANSAC threshold (Sampson distance)", true);
  integer("frontend", "min_features_ok", &f.min_features_ok, 0, 5000, "",
          "tracking is lost below this many features");

  integer("init", "keyframes", &pp.init_keyframes, 4, 100, "",
          "keyframes in the visual-inertial alignment window");
  real("init", "agreement_deg", &pp.init_agreement_deg, -1, 90, "deg",
       "accept an alignment when the one before (one keyframe fewer) agrees on gravity");
  real("init", "agreement_velocity", &pp.init_agreement_velocity, 0, 10, "",
       "... and on the first velocity, to this fraction of its magnitude");
  integer("init", "max_keyframes", &pp.init_max_keyframes, 4, 1000, "",
          "the window grows up to this many keyframes, then slides");
  real("init", "keyframe_interval_s", &pp.init_keyframe_interval_s, 0, 10, "s",
       "least time between the window's keyframes");
  flag("init", "allow_static", &pp.allow_static_init, "initialise from a static start");
  real("init", "static_window_s", &pp.static_init.window_s, 0.1, 60, "s",
       "IMU window that must be at rest for a static start");
  integer("init", "min_landmarks", &pp.alignment.min_landmarks, 3, 10000, "",
          "landmarks the alignment needs");
  real("init", "rotation_sigma", &pp.init_rotation_sigma, 0, 10, "rad",
       "prior on the first state's rotation after initialisation", true);
  real("init", "velocity_sigma", &pp.init_velocity_sigma, 0, 100, "m/s",
       "prior on the first state's velocity after initialisation", true);
  real("init", "gyro_bias_sigma", &pp.init_gyro_bias_sigma, 0, 10, "rad/s",
       "prior on the gyroscope bias after initialisation", true);
  real("init", "accel_bias_sigma", &pp.init_accel_bias_sigma, 0, 100, "m/s^2",
       "prior on the accelerometer bias after initialisation", true);
  real("init", "reinit_after_s", &pp.reinit_after_s, 0, 1e4, "s",
       "re-initialise after this long without usable features", true);

  real("guards", "max_speed", &pp.max_speed, 0, 1e4, "m/s",
       "an estimated speed above this is divergence: re-initialise", true);
  real("guards", "max_gyro_bias", &pp.max_gyro_bias, 0, 100, "rad/s",
       "an estimated gyroscope bias above this is divergence: re-initialise", true);
  real("guards", "max_accel_bias", &pp.max_accel_bias, 0, 1000, "m/s^2",
       "an estimated accelerometer bias above this is divergence: re-initialise", true);
  real("guards", "max_vision_outlier_fraction", &pp.max_vision_outlier_fraction, 0, 1, "",
       "more outliers than this fraction of a keyframe's landmarks, twice in a row, is "
       "divergence: re-initialise", true);
  return t;
}

}  // namespace

RunConfig loadRunConfig(const std::string& path, const RunConfig& base) {
  std::ifstream probe(path);
  if (!probe) throw InputError(path, 0, "", "cannot open configuration file");
  YAML::Node root;
  try {
    root = YAML::LoadFile(path);
  } catch (const YAML::Exception& e) {
    throw InputError(path, static_cast<std::size_t>(e.mark.line + 1), "",
                     fmt::format("not valid YAML: {}", e.msg));
  }
  RunConfig c = base;
  if (root.IsNull()) return c;  // an empty file changes nothing
  if (!root.IsMap()) throw InputError(path, lineOf(root), "", "expected a map of sections");
  std::vector<Param> params = table(c);
  std::map<std::string, std::map<std::string, Param*>> by_section;
  for (Param& p : params) by_section[p.section][p.key] = &p;
  const auto known = [](const auto& m) {
    std::string s;
    for (const auto& [k, v] : m) s += (s.empty() ? "" : ", ") + k;
    return s;
  };
  for (const auto& section : root) {
    const std::string name = keyName(path, section.first, "");
    const auto sit = by_section.find(name);
    if (sit == by_section.end()) {
      throw InputError(path, lineOf(section.first), name,
                       fmt::format("unknown section (known: {})", known(by_section)));
    }
    if (section.second.IsNull()) continue;
    if (!section.second.IsMap()) {
      throw InputError(path, lineOf(section.second), name, "expected a map of parameters");
    }
    for (const auto& entry : section.second) {
      const std::string key = keyName(path, entry.first, name);
      const auto kit = sit->second.find(key);
      if (kit == sit->second.end()) {
        throw InputError(path, lineOf(entry.first), name + "." + key,
                         fmt::format("unknown key (known in {}: {})", name, known(sit->second)));
      }
      kit->second->read(path, entry.second);
    }
  }
  if (c.pipeline.init_max_keyframes <= c.pipeline.init_keyframes) {
    throw InputError(path, 0, "init.max_keyframes",
                     fmt::format("{} must exceed init.keyframes ({}): the window must be able to "
                                 "grow",
                                 c.pipeline.init_max_keyframes, c.pipeline.init_keyframes));
  }
  return c;
}

std::string formatRunConfig(const RunConfig& config) {
  RunConfig c = config;
  const std::vector<Param> params = table(c);
  std::string out =
      "# mvio run configuration: the values in force. Every key is optional; unknown keys are\n"
      "# errors. Units in brackets.\n";
  std::string section;
  for (const Param& p : params) {
    if (p.section != section) {
      section = p.section;
      out += fmt::format("{}:\n", section);
    }
    std::string line = fmt::format("  {}: {}", p.key, p.print());
    const std::string comment = p.unit.empty() ? p.doc : fmt::format("[{}] {}", p.unit, p.doc);
    out += fmt::format("{:<44} # {}\n", line, comment);
  }
  return out;
}

ImuParams statedImuParams(const RunConfig& config, const std::optional<ImuParams>& dataset) {
  ImuParams imu = config.estimator.imu;
  if (config.use_dataset_imu_noise && dataset) {
    imu.gyro_noise_density = dataset->gyro_noise_density;
    imu.accel_noise_density = dataset->accel_noise_density;
    imu.gyro_random_walk = dataset->gyro_random_walk;
    imu.accel_random_walk = dataset->accel_random_walk;
  }
  return imu;
}

ImuParams recordingImuParams(const RunConfig& config, const std::optional<ImuParams>& dataset) {
  ImuParams imu = statedImuParams(config, dataset);
  imu.accel_noise_density *= config.accel_noise_scale;
  imu.accel_random_walk *= config.accel_random_walk_scale;
  return imu;
}

PipelineParams pipelineParamsFrom(const RunConfig& config, double focal_length_px,
                                  const Pose3& T_b_c) {
  PipelineParams p = config.pipeline;
  p.estimator = estimatorParamsFrom(config, focal_length_px);
  p.estimator.T_b_c = T_b_c;
  return p;
}

EstimatorParams estimatorParamsFrom(const RunConfig& config, double focal_length_px) {
  MVIO_ASSERT(focal_length_px > 0.0, "focal length {} must be positive", focal_length_px);
  EstimatorParams p = config.estimator;
  p.focal_length = focal_length_px;
  p.triangulation.max_reprojection_error = config.max_reprojection_error_px / focal_length_px;
  p.max_imu_gap_s = config.dataset.max_imu_gap_s;  // what the reader bridges as a gap
  return p;
}

}  // namespace mvio
