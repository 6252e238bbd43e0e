#include <mvio/experiments/replay.h>

#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <exception>
#include <filesystem>
#include <mutex>
#include <thread>

#include <fmt/format.h>

#include <mvio/core/error.h>
#include <mvio/io/dataset.h>
#include <mvio/io/euroc.h>
#include <mvio/io/euroc_writer.h>
#include <mvio/io/image_io.h>
#include <mvio/io/output.h>
#include <mvio/sim/imu_simulator.h>
#include <mvio/sim/recorded_trajectory.h>

namespace mvio {
namespace fs = std::filesystem;
namespace {

std::string requireFile(const fs::path& p, const std::string& what) {
  std::error_code ec;
  if (!fs::is_regular_file(p, ec)) {
    throw InputError(p.string(), 0, "", fmt::format("missing {}", what));
  }
  return p.string();
}

/// Removes a partly written folder unless it was renamed into place.
class TemporaryFolder {
 public:
  explicit TemporaryFolder(fs::path p) : path_(std::move(p)) {
    std::error_code ec;
    fs::remove_all(path_, ec);
    fs::create_directories(path_, ec);
    if (ec) throw InputError(path_.string(), 0, "", "cannot create: " + ec.message());
  }
  ~TemporaryFolder() {
    if (!kept_) {
      std::error_code ec;
      fs::remove_all(path_, ec);
    }
  }
  TemporaryFolder(const TemporaryFolder&) = delete;
  TemporaryFolder& operator=(const TemporaryFolder&) = delete;
  const fs::path& path() const { return path_; }
  void renameTo(const fs::path& target) {
    std::error_code ec;
    if (fs::exists(target, ec)) fs::remove(target, ec);  // an empty folder (checked before)
    fs::rename(path_, target, ec);
    if (ec) throw InputError(target.string(), 0, "", "cannot be written: " + ec.message());
    kept_ = true;
  }

 private:
  fs::path path_;
  bool kept_ = false;
};

}  // namespace

const char* toString(ReplayImu m) {
  return m == ReplayImu::kRecorded ? "recorded" : "synthetic";
}

ReplaySummary writeReplay(const std::string& source, const std::string& out,
                          const ReplayOptions& o,
                          const std::function<void(std::size_t, std::size_t)>& progress) {
  const auto start = std::chrono::steady_clock::now();
  std::error_code ec;
  if (!fs::is_directory(source, ec)) {
    throw InputError(source, 0, "", "the replay source is not a folder");
  }
  const fs::path base = fs::is_directory(fs::path(source) / "mav0", ec)
                            ? fs::path(source) / "mav0"
                            : fs::path(source);
  // "dir/" and "dir" are the same folder; the temporary one goes beside it, not inside.
  const fs::path target = fs::path(out).lexically_normal().parent_path() /
                          fs::path(out).lexically_normal().filename();
  if (out.empty() || target.filename().empty()) {
    throw InputError(out, 0, "", "not a folder name for the replay");
  }
  if (fs::exists(target, ec) && !(fs::is_directory(target, ec) && fs::is_empty(target, ec))) {
    throw InputError(out, 0, "", "exists and is not an empty folder: choose another --out");
  }
  if (o.render_noise < 0.0 || o.blur_exposure_ms < 0.0 || o.blur_samples < 1 ||
      o.exposure_variation < 0.0 || o.exposure_variation >= 1.0) {
    throw InputError("replay options", 0, "",
                     fmt::format("render noise {}, blur {} ms over {} samples, exposure variation "
                                 "{}: out of range",
                                 o.render_noise, o.blur_exposure_ms, o.blur_samples,
                                 o.exposure_variation));
  }
  const std::string imu_csv = requireFile(base / "imu0" / "data.csv", "IMU (imu0/data.csv)");
  const std::string gt_csv =
      requireFile(base / "state_groundtruth_estimate0" / "data.csv",
                  "ground truth (state_groundtruth_estimate0/data.csv)");
  const std::string frames_csv =
      requireFile(base / "cam0" / "data.csv", "frame times (cam0/data.csv)");
  const std::string cam_yaml =
      requireFile(base / "cam0" / "sensor.yaml", "camera calibration (cam0/sensor.yaml)");
  const fs::path imu_yaml = base / "imu0" / "sensor.yaml";
  const bool has_imu_yaml = fs::is_regular_file(imu_yaml, ec);

  const std::vector<ImuSample> imu = readEurocImu(imu_csv);
  const std::vector<GroundTruthState> gt = readEurocGroundTruth(gt_csv);
  if (gt.size() < 2) throw InputError(gt_csv, 0, "", "fewer than 2 ground-truth states");
  const CameraCalibration calib = readEurocCameraYaml(cam_yaml);
  const std::unique_ptr<CameraModel> camera = calib.makeModel();
  const std::vector<Timestamp> all_frames = readEurocFrameTimes(frames_csv);

  std::vector<Timestamp> gt_t;
  std::vector<NavState> gt_x;
  for (const auto& g : gt) {
    gt_t.push_back(g.t_ns);
    gt_x.emplace_back(g.T_w_b, g.v_w);
  }
  const sim::RecordedTrajectory trajectory(gt_t, gt_x);
  std::vector<Timestamp> frames;
  for (Timestamp t : all_frames) {
    if (trajectory.covers(t)) frames.push_back(t);
  }
  ReplaySummary summary;
  summary.frames = frames.size();
  summary.frames_outside = all_frames.size() - frames.size();
  if (frames.empty()) {
    throw InputError(frames_csv, 0, "",
                     fmt::format("the ground truth ({}, {} to {} ns) covers none of the {} frames "
                                 "({} to {} ns)",
                                 gt_csv, gt_t.front(), gt_t.back(), all_frames.size(),
                                 all_frames.front(), all_frames.back()));
  }
  summary.duration_s = nsToSeconds(frames.back() - frames.front());
  std::vector<Vec3> path;
  for (std::size_t k = 0; k < gt.size(); ++k) {
    path.push_back((gt[k].T_w_b * calib.T_b_c).translation());
    if (k > 0 && gt_t[k] >= frames.front() && gt_t[k - 1] <= frames.back()) {
      summary.distance_m += (gt[k].T_w_b.translation() - gt[k - 1].T_w_b.translation()).norm();
    }
  }
  summary.room = sim::boxRoomAround(path, o.seed);
  const sim::Scene scene(summary.room);
  sim::RenderOptions ro;
  ro.noise_sigma = o.render_noise;
  const sim::Renderer renderer(*camera, ro);

  TemporaryFolder tmp(target.parent_path() /
                      (target.filename().string() + fmt::format(".partial-{}", ::getpid())));
  const fs::path mav = tmp.path() / "mav0";
  fs::create_directories(mav / "cam0" / "data", ec);
  if (ec) throw InputError((mav / "cam0" / "data").string(), 0, "", "cannot create: " + ec.message());

  // IMU.
  if (o.imu == ReplayImu::kRecorded) {
    summary.imu_samples = imu.size();
    writeFileAtomically((mav / "imu0" / "data.csv").string(), readFileWhole(imu_csv));
    writeFileAtomically((mav / "state_groundtruth_estimate0" / "data.csv").string(),
                        readFileWhole(gt_csv));
  } else {
    if (!has_imu_yaml) {
      throw InputError(imu_yaml.string(), 0, "",
                       "missing: synthetic IMU readings need the stated noise (imu0/sensor.yaml)");
    }
    sim::ImuSimOptions so;
    so.params = readImuSensorYaml(imu_yaml.string());
    so.rate_hz = imu.size() > 1 ? static_cast<double>(imu.size() - 1) /
                                      nsToSeconds(imu.back().t_ns - imu.front().t_ns)
                                : 200.0;
    so.rate_hz = std::round(so.rate_hz);
    so.t0_ns = gt_t.front();
    so.duration_s = nsToSeconds(gt_t.back() - gt_t.front());
    so.add_noise = true;
    so.bias_random_walk = true;
    so.initial_bias = gt.front().bias;
    so.reading = sim::ImuReading::kIntervalConsistent;
    so.seed = o.seed;
    const sim::SimulatedImu s = sim::simulateImu(trajectory, so);
    summary.imu_samples = s.samples.size();
    writeEurocImu((mav / "imu0" / "data.csv").string(), s.samples);
    // The recorded poses and velocities, with the biases the synthetic readings carry.
    std::vector<GroundTruthState> truth = gt;
    std::size_t j = 0;
    for (auto& g : truth) {
      while (j + 1 < s.samples.size() && s.samples[j + 1].t_ns <= g.t_ns) ++j;
      g.bias = s.true_bias[j];
    }
    writeEurocGroundTruth((mav / "state_groundtruth_estimate0" / "data.csv").string(), truth);
  }
  if (has_imu_yaml) {
    writeFileAtomically((mav / "imu0" / "sensor.yaml").string(), readFileWhole(imu_yaml.string()));
  }
  writeFileAtomically((mav / "cam0" / "sensor.yaml").string(), readFileWhole(cam_yaml));
  if (fs::is_regular_file(base / "body.yaml", ec)) {
    writeFileAtomically((mav / "body.yaml").string(), readFileWhole((base / "body.yaml").string()));
  }

  // Images, on `threads` threads; each frame's noise comes from its own seed, so the result
  // does not depend on which thread renders it.
  const std::size_t n = frames.size();
  const int threads = std::max(
      1, o.threads > 0 ? o.threads : static_cast<int>(std::thread::hardware_concurrency()));
  const double exposure_s = 1e-3 * o.blur_exposure_ms;
  const auto poseAt = [&](double t_s) {
    const Timestamp t = std::clamp<Timestamp>(secondsToNs(t_s), trajectory.begin(),
                                              trajectory.end());
    return trajectory.stateAt(t).pose() * calib.T_b_c;
  };
  std::atomic<std::size_t> next{0};
  std::size_t done = 0;  // under `mutex`
  std::mutex mutex;
  std::exception_ptr failure;
  const auto work = [&] {
    for (std::size_t k = next++; k < n; k = next++) {
      try {
        const double t_s = nsToSeconds(frames[k]);
        std::vector<float> img;
        if (exposure_s > 0.0 && o.blur_samples > 1) {
          for (int m = 0; m < o.blur_samples; ++m) {
            const double a = (m + 0.5) / o.blur_samples - 0.5;
            const std::vector<float> one =
                renderer.renderIntensities(scene, poseAt(t_s + a * exposure_s));
            if (img.empty()) img.assign(one.size(), 0.0f);
            for (std::size_t i = 0; i < one.size(); ++i) img[i] += one[i];
          }
          for (float& v : img) v /= static_cast<float>(o.blur_samples);
        } else {
          img = renderer.renderIntensities(scene, poseAt(t_s));
        }
        if (o.exposure_variation > 0.0) {
          const double t_rel = nsToSeconds(frames[k] - frames.front());
          const auto gain =
              static_cast<float>(1.0 + o.exposure_variation * std::sin(2.0 * M_PI * t_rel / 8.0));
          for (float& v : img) v *= gain;
        }
        writeGrayPng((mav / "cam0" / "data" / fmt::format("{}.png", frames[k])).string(),
                     renderer.toImage(img, sim::frameNoiseSeed(o.seed, static_cast<std::int64_t>(k))));
        const std::lock_guard<std::mutex> lock(mutex);  // the count and its report in order
        ++done;
        if (progress) progress(done, n);
      } catch (...) {
        const std::lock_guard<std::mutex> lock(mutex);
        if (!failure) failure = std::current_exception();
        next = n;  // the others stop after their frame
      }
    }
  };
  std::vector<std::thread> pool;
  try {
    for (int i = 1; i < threads; ++i) pool.emplace_back(work);
  } catch (...) {  // a thread could not be started: stop the others, then report
    next = n;
    for (auto& t : pool) t.join();
    throw;
  }
  work();
  for (auto& t : pool) t.join();
  if (failure) std::rethrow_exception(failure);
  std::string list = "#timestamp [ns],filename\n";
  for (Timestamp t : frames) list += fmt::format("{},{}.png\n", t, t);
  writeFileAtomically((mav / "cam0" / "data.csv").string(), list);

  const sim::SceneParams& r = summary.room;
  writeFileAtomically(
      (tmp.path() / "replay.yaml").string(),
      fmt::format("# mvio simulate --replay: the cam0 images are rendered, at the recording's\n"
                  "# frame times, from the ground truth composed with cam0's T_BS, in a textured\n"
                  "# box room around the trajectory.\n"
                  "source: \"{}\"\nimu: {}\nseed: {}\nrender_noise: {}\nblur_exposure_ms: {}\n"
                  "blur_samples: {}\nexposure_variation: {}\nframes: {}\n"
                  "frames_outside_ground_truth: {}\nroom:\n  x: [{}, {}]\n  y: [{}, {}]\n"
                  "  z: [{}, {}]\n",
                  source, toString(o.imu), o.seed, o.render_noise, o.blur_exposure_ms,
                  o.blur_samples, o.exposure_variation, summary.frames, summary.frames_outside,
                  r.box_min.x(), r.box_max.x(), r.box_min.y(), r.box_max.y(), r.floor_z,
                  r.floor_z + r.room_height));
  tmp.renameTo(target);
  summary.seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return summary;
}

}  // namespace mvio
