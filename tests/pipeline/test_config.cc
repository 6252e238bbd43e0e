// The run configuration: every parameter survives print -> load, and bad files are refused
// with the file, line and key.
#include <gtest/gtest.h>

#include <mvio/core/error.h>
#include <mvio/pipeline/config.h>

#include "testing/temp_dir.h"

namespace mvio {
namespace {

TEST(RunConfig, PrintedConfigurationLoadsBackToTheSameValues) {
  RunConfig c;
  c.estimator.imu.gyro_noise_density = 1.25e-4;
  c.estimator.imu.accel_random_walk = 7e-3;
  c.estimator.imu.gravity_w = Vec3(0, 0, -9.80665);
  c.use_dataset_imu_noise = false;
  c.accel_noise_scale = 2.5;
  c.accel_random_walk_scale = 0.5;
  c.estimator.pixel_sigma = 0.75;
  c.max_reprojection_error_px = 4.5;
  c.estimator.triangulation.min_parallax_deg = 2.5;
  c.estimator.triangulation.refinement_iterations = 7;
  c.estimator.prior_velocity_sigma = 0.2;
  c.estimator.isam2.relinearize_skip = 3;
  c.estimator.isam2.relinearize_thresholds['x'].tail<3>().setConstant(0.02);
  c.estimator.isam2.relinearize_thresholds['b'].head<3>().setConstant(0.001);
  c.estimator.isam2.wildfire_threshold = 0.01;
  c.estimator.warmup_keyframes = 4;
  c.estimator.extra_updates_warmup_only = false;
  c.dataset.imu_gap_policy = ImuGapPolicy::kRefuse;
  c.dataset.max_imu_gap_s = 0.04;
  c.keyframe_every_frames = 5;
  testing::TempDir dir;
  const std::string text = formatRunConfig(c);
  const RunConfig r = loadRunConfig(dir.write("c.yaml", text));
  EXPECT_EQ(formatRunConfig(r), text);
  EXPECT_EQ(r.estimator.imu.gyro_noise_density, 1.25e-4);
  EXPECT_EQ(r.estimator.imu.gravity_w.z(), -9.80665);
  EXPECT_FALSE(r.use_dataset_imu_noise);
  EXPECT_EQ(r.accel_noise_scale, 2.5);
  EXPECT_EQ(r.accel_random_walk_scale, 0.5);
  EXPECT_EQ(r.estimator.triangulation.refinement_iterations, 7);
  EXPECT_EQ(r.estimator.isam2.relinearize_thresholds.at('x')(3), 0.02);
  EXPECT_EQ(r.estimator.isam2.relinearize_thresholds.at('x')(0), 0.005);  // untouched
  EXPECT_EQ(r.estimator.isam2.relinearize_thresholds.at('b')(0), 0.001);
  EXPECT_EQ(r.dataset.imu_gap_policy, ImuGapPolicy::kRefuse);
  EXPECT_EQ(r.keyframe_every_frames, 5);
  EXPECT_EQ(r.estimator.warmup_keyframes, 4);
  EXPECT_FALSE(r.estimator.extra_updates_warmup_only);
  // The defaults differ from every value set above, so the round trip is not vacuous.
  EXPECT_NE(formatRunConfig(RunConfig{}), text);
}

TEST(RunConfig, ARecordingsImuNoiseIsTheStatedOneWithTheAccelerometerScales) {
  ImuParams dataset;
  dataset.gyro_noise_density = 1e-4;
  dataset.accel_noise_density = 2e-3;
  dataset.gyro_random_walk = 2e-5;
  dataset.accel_random_walk = 3e-3;
  dataset.gravity_w = Vec3(0, 0, -1.0);  // a dataset's gravity is never taken
  RunConfig c;
  c.estimator.imu.gravity_w = Vec3(0, 0, -9.80665);
  c.estimator.imu.accel_noise_density = 5e-3;
  c.estimator.imu.accel_random_walk = 1e-3;
  // The defaults: x8 white noise, x0.25 random walk, on the dataset's densities.
  ImuParams imu = recordingImuParams(c, dataset);
  EXPECT_DOUBLE_EQ(imu.accel_noise_density, 1.6e-2);
  EXPECT_DOUBLE_EQ(imu.accel_random_walk, 7.5e-4);
  EXPECT_EQ(imu.gyro_noise_density, 1e-4);  // the gyroscope as stated
  EXPECT_EQ(imu.gyro_random_walk, 2e-5);
  EXPECT_EQ(imu.gravity_w.z(), -9.80665);
  const ImuParams stated = statedImuParams(c, dataset);
  EXPECT_EQ(stated.accel_noise_density, 2e-3);
  EXPECT_EQ(stated.accel_random_walk, 3e-3);
  // Without dataset noise (or not using it), the imu section's densities are scaled.
  EXPECT_DOUBLE_EQ(recordingImuParams(c, std::nullopt).accel_noise_density, 4e-2);
  c.use_dataset_imu_noise = false;
  EXPECT_DOUBLE_EQ(recordingImuParams(c, dataset).accel_random_walk, 2.5e-4);
  // Scales of 1 use the stated noise.
  testing::TempDir dir;
  const RunConfig one = loadRunConfig(dir.write(
      "c.yaml", "imu:\n  accelerometer_noise_scale: 1\n  accelerometer_random_walk_scale: 1\n"));
  imu = recordingImuParams(one, dataset);
  EXPECT_EQ(imu.accel_noise_density, 2e-3);
  EXPECT_EQ(imu.accel_random_walk, 3e-3);
}

TEST(RunConfig, APartialFileChangesOnlyItsKeys) {
  testing::TempDir dir;
  const RunConfig r = loadRunConfig(dir.write("c.yaml", "vision:\n  pixel_sigma: 2.0\n"));
  EXPECT_EQ(r.estimator.pixel_sigma, 2.0);
  RunConfig expected;
  expected.estimator.pixel_sigma = 2.0;
  EXPECT_EQ(formatRunConfig(r), formatRunConfig(expected));
  EXPECT_EQ(formatRunConfig(loadRunConfig(dir.write("e.yaml", ""))), formatRunConfig(RunConfig{}));
}

void expectRefused(const std::string& text, std::size_t line, const std::string& key,
                   const std::string& phrase) {
  testing::TempDir dir;
  const std::string f = dir.write("c.yaml", text);
  try {
    loadRunConfig(f);
    FAIL() << "accepted: " << text;
  } catch (const InputError& e) {
    const std::string msg = e.what();
    EXPECT_EQ(e.source(), f) << msg;
    EXPECT_EQ(e.line(), line) << msg;
    EXPECT_EQ(e.field(), key) << msg;
    EXPECT_NE(msg.find(phrase), std::string::npos) << msg;
  }
}

TEST(RunConfig, BadFilesAreRefusedWithLineAndKey) {
  expectRefused("visoin:\n  pixel_sigma: 1\n", 1, "visoin", "unknown section");
  expectRefused("vision:\n  pixel_sigma: 1\n  pixel_sigmaa: 2\n", 3, "vision.pixel_sigmaa",
                "unknown key");
  expectRefused("vision:\n  pixel_sigma: one\n", 2, "vision.pixel_sigma", "expected a number");
  expectRefused("vision:\n  pixel_sigma: -1\n", 2, "vision.pixel_sigma", "outside the allowed");
  expectRefused("vision:\n  pixel_sigma: .nan\n", 2, "vision.pixel_sigma", "not a finite");
  expectRefused("isam2:\n  relinearize_skip: 2.5\n", 2, "isam2.relinearize_skip",
                "expected an integer");
  expectRefused("imu:\n  use_dataset_noise: maybe\n", 2, "imu.use_dataset_noise",
                "expected true or false");
  expectRefused("imu:\n  gravity_z: 0.1\n", 2, "imu.gravity_z", "not a plausible gravity");
  expectRefused("imu:\n  accelerometer_noise_scale: 0\n", 2, "imu.accelerometer_noise_scale",
                "outside the allowed");
  expectRefused("dataset:\n  imu_gap_policy: ignore\n", 2, "dataset.imu_gap_policy",
                "not one of refuse, bridge");
  expectRefused("vision: [1, 2]\n", 1, "vision", "expected a map");
  expectRefused("vision:\n  pixel_sigma: [1\n", 3, "", "not valid YAML");
  expectRefused("- 1\n- 2\n", 1, "", "expected a map of sections");
}

TEST(RunConfig, MissingFileIsAnInputError) {
  EXPECT_THROW(loadRunConfig("/nonexistent/mvio.yaml"), InputError);
}

TEST(RunConfig, EstimatorParamsConvertThePixelGate) {
  RunConfig c;
  c.max_reprojection_error_px = 6.0;
  const EstimatorParams p = estimatorParamsFrom(c, 300.0);
  EXPECT_DOUBLE_EQ(p.triangulation.max_reprojection_error, 0.02);
  EXPECT_DOUBLE_EQ(p.focal_length, 300.0);
}

}  // namespace
}  // namespace mvio
