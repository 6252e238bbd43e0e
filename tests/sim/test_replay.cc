// Replaying a recording's motion (`mvio simulate --replay`, experiments/replay.h): the box
// room's images land where the recording's distorted camera projects the scene, the recorded
// IMU and ground truth are copied byte for byte, the frames are the recording's own times
// inside the ground truth's span, synthetic readings integrate to the ground truth, the
// output does not depend on the thread count, and bad input is refused by name.
#include <algorithm>
#include <cmath>
#include <set>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>
#include <string>

#include <fmt/format.h>
#include <gtest/gtest.h>

#include <mvio/experiments/replay.h>
#include <mvio/imu/preintegration.h>
#include <mvio/io/dataset.h>
#include <mvio/io/euroc.h>
#include <mvio/io/image_io.h>
#include <mvio/sim/recorded_trajectory.h>
#include <mvio/sim/renderer.h>

#include "testing/run_cli.h"
#include "testing/temp_dir.h"

namespace mvio {
namespace {

namespace fs = std::filesystem;
const std::string kFixture = std::string(MVIO_FIXTURES_DIR) + "/euroc_mini";

using testing::slurp;

// The box room's images are the scene projected through the recording's camera model with
// its distortion: each pixel of a noise-free render against the mean of the scene's albedo
// over the pixel, computed independently by brute force (12 x 12 sub-pixel samples, each
// unprojected exactly by the camera model and intersected with the scene). A pixel crossed
// by an edge differs by the fraction of its area the edge is misplaced by, times the edge's
// contrast: every pixel agrees to 0.1 px of edge displacement. Ignoring the distortion
// (EuRoC's moves the image's edges by up to 40 px) fails this by far, as a control shows.
TEST(Replay, BoxRoomImagesAreTheSceneThroughTheDistortedCamera) {
  const CameraCalibration calib = readEurocCameraYaml(kFixture + "/mav0/cam0/sensor.yaml");
  const std::unique_ptr<CameraModel> camera = calib.makeModel();
  const PinholeRadtan pinhole(752, 480, {calib.fx, calib.fy, calib.cx, calib.cy});
  const std::vector<Vec3> path{Vec3(0, 0, 1), Vec3(4, 3, 2)};
  const sim::SceneParams sp = sim::boxRoomAround(path, 7);
  ASSERT_EQ(sp.shape, sim::RoomShape::kBox);
  EXPECT_NEAR(sp.box_min.x(), -1.5, 1e-9);  // margin 1.5 m: a quarter of 4 m is less
  EXPECT_NEAR(sp.box_max.y(), 4.5, 1e-9);
  EXPECT_NEAR(sp.floor_z, 0.0, 1e-9);      // 1 m below the path
  EXPECT_NEAR(sp.floor_z + sp.room_height, 4.0, 1e-9);
  const sim::Scene scene(sp);
  sim::RenderOptions ro;
  ro.noise_sigma = 0.0;
  ro.samples_per_pixel = 34;
  // Camera z forward (horizontal at pitch 0), x right, y down; yaw about world z.
  const auto view = [](double yaw, double pitch, const Vec3& p) {
    Mat3 base;
    base.col(0) = Vec3(0, -1, 0);
    base.col(1) = Vec3(0, 0, -1);
    base.col(2) = Vec3(1, 0, 0);
    const Mat3 R = Eigen::AngleAxisd(yaw, Vec3::UnitZ()).toRotationMatrix() * base *
                   Eigen::AngleAxisd(pitch, Vec3::UnitX()).toRotationMatrix();
    return Pose3(SO3::fromMatrix(R), p);
  };
  std::mt19937 rng(5);
  std::uniform_int_distribution<int> col(0, 751), row(0, 479);
  std::set<int> surfaces;
  for (const Pose3& T_w_c : {view(0.3, 0.35, Vec3(1.0, 1.0, 1.2)),
                             view(M_PI * 0.75, -0.45, Vec3(2.5, 1.0, 1.5))}) {
    const std::vector<float> I = sim::Renderer(*camera, ro).renderIntensities(scene, T_w_c);
    const std::vector<float> I_pin = sim::Renderer(pinhole, ro).renderIntensities(scene, T_w_c);
    int edges = 0;
    double worst = 0.0, worst_pinhole = 0.0;
    for (int n = 0; n < 3000; ++n) {
      const int i = col(rng), j = row(rng);
      double sum = 0.0, lo = 255.0, hi = 0.0;
      bool ok = true;
      constexpr int kSub = 12;
      for (int a = 0; a < kSub && ok; ++a) {
        for (int b = 0; b < kSub && ok; ++b) {
          const Vec2 uv(i - 0.5 + (a + 0.5) / kSub, j - 0.5 + (b + 0.5) / kSub);
          Vec3 bearing;
          ok = camera->unproject(uv, &bearing) == ProjectionStatus::kOk;
          const auto hit = scene.intersect(T_w_c.translation(), T_w_c.rotation() * bearing);
          ok = ok && hit.has_value();
          if (!ok) break;
          surfaces.insert(static_cast<int>(hit->surface));
          const double g = scene.albedo(hit->surface, hit->st);
          sum += g;
          lo = std::min(lo, g);
          hi = std::max(hi, g);
        }
      }
      if (!ok || hi == lo) continue;  // uniform pixels say nothing about edges
      ++edges;
      const double brute = sum / (kSub * kSub);
      const std::size_t k = static_cast<std::size_t>(j) * 752 + static_cast<std::size_t>(i);
      const double shift = std::abs(I[k] - brute) / (hi - lo);  // [px] of edge displacement
      EXPECT_LT(shift, 0.1) << "pixel (" << i << ", " << j << "): rendered " << I[k]
                            << ", brute force " << brute;
      worst = std::max(worst, shift);
      worst_pinhole = std::max(worst_pinhole, std::abs(I_pin[k] - brute) / (hi - lo));
    }
    EXPECT_GE(edges, 100);
    std::printf("%d edge pixels: within %.3f px of the projection (%.2f ignoring distortion)\n",
                edges, worst, worst_pinhole);
    EXPECT_GT(worst_pinhole, 0.5);
  }
  EXPECT_EQ(surfaces.size(), 3u) << "samples on the walls, the floor and the ceiling";
}

// The box room's geometry, checked against a brute-force intersection with its six planes:
// every ray from inside hits the nearest plane ahead of it, on the surface the hit names;
// pointAt inverts the surface coordinates on all four walls, the floor and the ceiling; and
// the wall's coordinate runs on continuously around the corners (and wraps at the last one).
TEST(Replay, BoxRoomRaysHitTheNearestWallAndSurfaceCoordinatesInvert) {
  const sim::SceneParams sp = sim::boxRoomAround({Vec3(-1, 0.5, 0.3), Vec3(3, 2.5, 1.5)}, 2);
  const sim::Scene scene(sp);
  const Vec2 lo = sp.box_min, hi = sp.box_max;
  const double z0 = sp.floor_z, z1 = sp.floor_z + sp.room_height;
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> u01(0.0, 1.0);
  std::normal_distribution<double> n01(0.0, 1.0);
  std::set<int> walls;
  for (int n = 0; n < 2000; ++n) {
    const Vec3 o(lo.x() + (hi.x() - lo.x()) * (0.05 + 0.9 * u01(rng)),
                 lo.y() + (hi.y() - lo.y()) * (0.05 + 0.9 * u01(rng)),
                 z0 + (z1 - z0) * (0.05 + 0.9 * u01(rng)));
    const Vec3 d(n01(rng), n01(rng), n01(rng));
    const auto hit = scene.intersect(o, d);
    ASSERT_TRUE(hit.has_value());
    // The nearest of the six planes ahead.
    double best = 1e300;
    int face = -1;  // 0..3 walls y = lo, x = hi, y = hi, x = lo; 4 floor; 5 ceiling
    const double planes[6] = {(lo.y() - o.y()) / d.y(), (hi.x() - o.x()) / d.x(),
                              (hi.y() - o.y()) / d.y(), (lo.x() - o.x()) / d.x(),
                              (z0 - o.z()) / d.z(),     (z1 - o.z()) / d.z()};
    for (int f = 0; f < 6; ++f) {
      if (planes[f] > 0 && planes[f] < best) {
        best = planes[f];
        face = f;
      }
    }
    EXPECT_NEAR(hit->t, best, 1e-9 * best);
    const sim::Surface expected =
        face == 4 ? sim::Surface::kFloor : face == 5 ? sim::Surface::kCeiling : sim::Surface::kWall;
    EXPECT_EQ(hit->surface, expected);
    EXPECT_LT((scene.pointAt(hit->surface, hit->st) - hit->point).norm(), 1e-9);
    if (face < 4) walls.insert(face);
  }
  EXPECT_EQ(walls.size(), 4u);
  // Along the perimeter: corner (x_max, y_min) is at s = Lx, (x_max, y_max) at Lx + Ly, ...
  const double lx = hi.x() - lo.x(), ly = hi.y() - lo.y();
  EXPECT_NEAR(scene.wallLength(), 2 * (lx + ly), 1e-12);
  const double z = 0.5 * (z0 + z1);
  EXPECT_LT((scene.pointAt(sim::Surface::kWall, Vec2(lx, z)) - Vec3(hi.x(), lo.y(), z)).norm(), 1e-9);
  EXPECT_LT((scene.pointAt(sim::Surface::kWall, Vec2(lx + ly, z)) - Vec3(hi.x(), hi.y(), z)).norm(),
            1e-9);
  EXPECT_LT((scene.pointAt(sim::Surface::kWall, Vec2(2 * lx + ly, z)) - Vec3(lo.x(), hi.y(), z)).norm(),
            1e-9);
  EXPECT_LT((scene.pointAt(sim::Surface::kWall, Vec2(2 * (lx + ly), z)) - Vec3(lo.x(), lo.y(), z)).norm(),
            1e-9);
}

// The recorded trajectory interpolates on the manifold and returns the samples at their times.
TEST(Replay, RecordedTrajectoryInterpolatesOnTheManifold) {
  const std::vector<GroundTruthState> gt =
      readEurocGroundTruth(kFixture + "/mav0/state_groundtruth_estimate0/data.csv");
  std::vector<Timestamp> t;
  std::vector<NavState> x;
  for (const auto& g : gt) {
    t.push_back(g.t_ns);
    x.emplace_back(g.T_w_b, g.v_w);
  }
  const sim::RecordedTrajectory traj(t, x);
  for (std::size_t k = 0; k < gt.size(); k += 7) {
    const NavState s = traj.stateAt(t[k]);
    EXPECT_LT((s.position() - x[k].position()).norm(), 1e-12);
    EXPECT_LT(s.rotation().local(x[k].rotation()).norm(), 1e-12);
  }
  const Timestamp mid = t[10] + (t[11] - t[10]) / 2;
  const NavState s = traj.stateAt(mid);
  const Vec3 half = x[10].rotation().local(x[11].rotation()) / 2;
  EXPECT_LT(x[10].rotation().retract(half).local(s.rotation()).norm(), 1e-9);
  EXPECT_LT((s.position() - 0.5 * (x[10].position() + x[11].position())).norm(), 1e-6);
}

// `mvio simulate --replay` on a recording excerpt: the recorded IMU and the ground truth are
// copied byte for byte, cam0/data.csv lists the recording's frame times inside the ground
// truth's span (one added before it is left out and counted), each image is the camera's size,
// and the output is the same with one thread or two.
TEST(Replay, CopiesTheRecordingAndRendersAtItsFrameTimes) {
  testing::TempDir dir;
  const fs::path src = dir.path() / "src";
  fs::copy(kFixture, src, fs::copy_options::recursive);
  fs::permissions(src / "mav0" / "cam0" / "data.csv", fs::perms::owner_write,
                  fs::perm_options::add);
  {
    std::string frames = slurp(src / "mav0" / "cam0" / "data.csv");
    const std::vector<Timestamp> times = readEurocFrameTimes((src / "mav0/cam0/data.csv").string());
    const std::size_t header = frames.find('\n') + 1;
    const Timestamp early = times.front() - 1'000'000'000;  // before the ground truth
    frames.insert(header, fmt::format("{},{}.png\n", early, early));
    std::ofstream(src / "mav0" / "cam0" / "data.csv", std::ios::binary) << frames;
  }
  const auto replay = [&](const std::string& out, int threads) {
    return testing::runCli(fmt::format("simulate --replay '{}' --out '{}' --threads {} --seed 3",
                                       src.string(), out, threads));
  };
  const std::string a = (dir.path() / "a").string(), b = (dir.path() / "b").string();
  const auto ra = replay(a, 2);
  ASSERT_EQ(ra.status, 0) << ra.out;
  EXPECT_NE(ra.out.find("6 frames"), std::string::npos) << ra.out;
  EXPECT_NE(ra.out.find("1 outside the ground truth"), std::string::npos) << ra.out;
  EXPECT_EQ(slurp(fs::path(a) / "mav0/imu0/data.csv"), slurp(src / "mav0/imu0/data.csv"));
  EXPECT_EQ(slurp(fs::path(a) / "mav0/state_groundtruth_estimate0/data.csv"),
            slurp(src / "mav0/state_groundtruth_estimate0/data.csv"));
  EXPECT_EQ(slurp(fs::path(a) / "mav0/cam0/sensor.yaml"), slurp(src / "mav0/cam0/sensor.yaml"));
  const std::vector<Timestamp> written =
      readEurocFrameTimes((fs::path(a) / "mav0/cam0/data.csv").string());
  std::vector<Timestamp> original =
      readEurocFrameTimes((src / "mav0/cam0/data.csv").string());
  original.erase(original.begin());  // the added one, outside the ground truth
  EXPECT_EQ(written, original);
  // The replay is a recording mvio (and any EuRoC reader) opens, images included.
  const Dataset d = openDataset(a);
  ASSERT_EQ(d.images.size(), 6u);
  for (const auto& im : d.images) {
    const GrayImage g = readGrayImage(im.path);
    EXPECT_EQ(g.width, 752);
    EXPECT_EQ(g.height, 480);
  }
  const auto rb = replay(b, 1);
  ASSERT_EQ(rb.status, 0) << rb.out;
  for (Timestamp t : written) {
    const std::string name = fmt::format("mav0/cam0/data/{}.png", t);
    EXPECT_EQ(slurp(fs::path(a) / name), slurp(fs::path(b) / name)) << name;
  }
  // A second replay into the same folder is refused, and leaves it as it was.
  const auto again = replay(a, 2);
  EXPECT_EQ(again.status, 2) << again.out;
  EXPECT_NE(again.out.find("not an empty folder"), std::string::npos) << again.out;
  EXPECT_TRUE(fs::exists(fs::path(a) / "replay.yaml"));
}

// Synthetic readings along the ground truth reproduce it: integrated from the first
// ground-truth state with its bias, they land on the last one (within the stated noise).
TEST(Replay, SyntheticImuIntegratesToTheGroundTruth) {
  testing::TempDir dir;
  const std::string out = (dir.path() / "syn").string();
  ReplayOptions o;
  o.imu = ReplayImu::kSynthetic;
  o.threads = 1;
  const ReplaySummary s = writeReplay(kFixture, out, o);
  EXPECT_EQ(s.frames, 6u);
  const std::vector<ImuSample> imu = readEurocImu(out + "/mav0/imu0/data.csv");
  const std::vector<GroundTruthState> gt =
      readEurocGroundTruth(out + "/mav0/state_groundtruth_estimate0/data.csv");
  ASSERT_GE(imu.size(), 50u);
  const ImuParams params = readImuSensorYaml(kFixture + "/mav0/imu0/sensor.yaml");
  PreintegratedImu pim(params, gt.front().bias);
  for (std::size_t k = 0; k + 1 < imu.size(); ++k) {
    pim.integrate(imu[k].omega_b, imu[k].acc_b, nsToSeconds(imu[k + 1].t_ns - imu[k].t_ns));
  }
  const NavState x0(gt.front().T_w_b, gt.front().v_w);
  const NavState x1 = pim.predict(x0, gt.front().bias);
  const auto end = std::find_if(gt.begin(), gt.end(),
                                [&](const GroundTruthState& g) { return g.t_ns >= imu.back().t_ns; });
  ASSERT_NE(end, gt.end());
  EXPECT_LT(x1.rotation().local(end->T_w_b.rotation()).norm(), 2e-3);  // rad
  EXPECT_LT((x1.velocity() - end->v_w).norm(), 0.01);                   // m/s
  EXPECT_LT((x1.position() - end->T_w_b.translation()).norm(), 0.005);  // m
}

// Bad input is refused with the file named, and nothing is written.
TEST(Replay, RefusesBadInputByName) {
  testing::TempDir dir;
  const fs::path src = dir.path() / "src";
  fs::copy(kFixture, src, fs::copy_options::recursive);
  const std::string out = (dir.path() / "out").string();
  fs::permissions(src / "mav0" / "cam0", fs::perms::owner_all, fs::perm_options::add);
  fs::remove(src / "mav0" / "cam0" / "sensor.yaml");
  auto r = testing::runCli(fmt::format("simulate --replay '{}' --out '{}'", src.string(), out));
  EXPECT_EQ(r.status, 2) << r.out;
  EXPECT_NE(r.out.find("cam0/sensor.yaml"), std::string::npos) << r.out;
  EXPECT_FALSE(fs::exists(out));
  fs::copy_file(kFixture + "/mav0/cam0/sensor.yaml", src / "mav0" / "cam0" / "sensor.yaml");
  // Frame times the ground truth does not cover.
  fs::permissions(src / "mav0" / "cam0" / "data.csv", fs::perms::owner_write,
                  fs::perm_options::add);
  std::ofstream(src / "mav0" / "cam0" / "data.csv", std::ios::binary)
      << "#timestamp [ns],filename\n1000,1000.png\n2000,2000.png\n";
  r = testing::runCli(fmt::format("simulate --replay '{}' --out '{}'", src.string(), out));
  EXPECT_EQ(r.status, 2) << r.out;
  EXPECT_NE(r.out.find("covers none of the 2 frames"), std::string::npos) << r.out;
  EXPECT_FALSE(fs::exists(out));
  r = testing::runCli(fmt::format("simulate --replay '{}' --out '{}' --imu other", src.string(), out));
  EXPECT_EQ(r.status, 2) << r.out;
  EXPECT_NE(r.out.find("recorded, synthetic"), std::string::npos) << r.out;
}

}  // namespace
}  // namespace mvio
