// Rendered images of the simulated scenario: markers at known 3D points land where the
// camera model projects them, intersect() inverts the projection, the noise is what was
// asked for and reproducible, the texture gives corners everywhere and KLT tracks them to
// their true reprojections, PNG files round-trip, and `mvio simulate --render` writes the
// EuRoC image layout.
#include <algorithm>
#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>
#include <string>

#include <fmt/format.h>
#include <gtest/gtest.h>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/video/tracking.hpp>

#include <mvio/core/error.h>
#include <mvio/core/random.h>
#include <mvio/io/image_io.h>
#include <mvio/sim/renderer.h>

#include "testing/run_cli.h"
#include "testing/temp_dir.h"

namespace mvio::sim {
namespace {

// One scenario and its scene for every test (the scene's texture takes some 50 ms to paint).
struct Fixture {
  VioScenarioParams params;
  VioScenario scenario;
  Scene scene;
  PinholeRadtan camera;
  Fixture()
      : params([] {
          VioScenarioParams p;
          p.num_landmarks = 1;
          return p;
        }()),
        scenario(makeVioScenario(params)),
        scene(sceneParamsFor(params)),
        camera(scenarioCamera(params)) {}
};
const Fixture& fixture() {
  static const Fixture f;
  return f;
}

cv::Mat toMat(const GrayImage& img) {
  return cv::Mat(img.height, img.width, CV_8UC1, const_cast<std::uint8_t*>(img.pixels.data()));
}

Vec3 worldDirection(const CameraModel& cam, const Pose3& T_w_c, const Vec2& uv) {
  Vec3 b;
  EXPECT_EQ(cam.unproject(uv, &b), ProjectionStatus::kOk);
  return T_w_c.rotation() * b;
}

Vec2 projectWorld(const CameraModel& cam, const Pose3& T_w_c, const Vec3& p_w,
                  ProjectionStatus* status = nullptr) {
  Vec2 uv(-1, -1);
  const ProjectionStatus s = cam.project(T_w_c.inverse() * p_w, &uv);
  if (status) *status = s;
  return uv;
}

Vec3 surfaceNormal(const Scene& scene, const SurfaceHit& h) {
  switch (h.surface) {
    case Surface::kWall:
      return -Vec3(h.point.x(), h.point.y(), 0.0) / scene.params().room_radius;
    case Surface::kFloor:
      return Vec3::UnitZ();
    case Surface::kCeiling:
      return -Vec3::UnitZ();
  }
  return Vec3::Zero();
}

// X-corner markers where a 3x5 grid of pixels sees the scene (those that fit on their
// surface and are not too oblique), about 14 px in half-size.
std::vector<std::pair<Vec3, Surface>> placeMarkers(Scene* scene, const CameraModel& camera,
                                                   const Pose3& T_w_c) {
  std::vector<std::pair<Vec3, Surface>> markers;
  for (double v : {70.0, 240.0, 410.0}) {
    for (double u : {90.0, 250.0, 376.0, 520.0, 660.0}) {
      const Vec3 d = worldDirection(camera, T_w_c, Vec2(u, v));
      const auto hit = scene->intersect(T_w_c.translation(), d);
      EXPECT_TRUE(hit);
      if (!hit) continue;
      const double cos_incidence = std::abs(surfaceNormal(*scene, *hit).dot(d));
      if (cos_incidence < 0.3) continue;  // too oblique for the corner window
      const double half = std::min(0.6, 14.0 * hit->t / (camera.focalLength() * cos_incidence));
      const double r = hit->point.head<2>().norm(), z = hit->point.z();
      if (hit->surface == Surface::kWall ? z < half || z > scene->params().room_height - half
                                         : r + 1.5 * half > scene->params().room_radius) {
        continue;  // the marker would not fit on its surface
      }
      markers.emplace_back(scene->addMarker(hit->surface, hit->st, half), hit->surface);
    }
  }
  return markers;
}

// The marker's centre by OpenCV's cornerSubPix, from 1.5 px away, on the image smoothed with
// a Gaussian of 1 px (symmetric, so it moves no corner, but it removes most of cornerSubPix's
// own bias on sharp edges); minus the true position.
double markerError(const GrayImage& img, const Vec2& truth) {
  cv::Mat smooth;
  cv::GaussianBlur(toMat(img), smooth, cv::Size(0, 0), 1.0);
  std::vector<cv::Point2f> pt{
      cv::Point2f(static_cast<float>(truth.x() + 1.3), static_cast<float>(truth.y() - 0.8))};
  cv::cornerSubPix(smooth, pt, cv::Size(5, 5), cv::Size(-1, -1),
                   cv::TermCriteria(cv::TermCriteria::EPS + cv::TermCriteria::COUNT, 100, 1e-4));
  return (Vec2(pt[0].x, pt[0].y) - truth).norm();
}

// (a) X-corner markers at known 3D points on the wall, the floor and the ceiling, seen from
// the trajectory and located with sub-pixel precision, sit at camera.project of those points.
TEST(Renderer, MarkersAppearWhereTheCameraProjectsThem) {
  const Fixture& f = fixture();
  std::array<int, 3> per_surface{0, 0, 0};
  std::array<std::vector<double>, 2> errors;
  for (double t_s : {0.0, 2.35, 13.7, 33.3}) {
    const Pose3 T_w_c = cameraPose(f.scenario, secondsToNs(t_s));
    Scene scene = f.scene;
    const auto markers = placeMarkers(&scene, f.camera, T_w_c);
    for (const auto& m : markers) ++per_surface[static_cast<int>(m.second)];
    for (int noisy = 0; noisy < 2; ++noisy) {
      RenderOptions o;
      o.noise_sigma = noisy ? 2.0 : 0.0;
      const GrayImage img = Renderer(f.camera, o).render(scene, T_w_c);
      for (const auto& [m, surface] : markers) {
        ProjectionStatus st;
        const Vec2 truth = projectWorld(f.camera, T_w_c, m, &st);
        ASSERT_EQ(st, ProjectionStatus::kOk);
        const double err = markerError(img, truth);
        errors[noisy].push_back(err);
        EXPECT_LT(err, 0.15) << toString(surface) << " marker at " << m.transpose() << " seen at "
                             << truth.transpose() << ", t=" << t_s;
      }
    }
  }
  EXPECT_GE(per_surface[0], 10);  // wall
  EXPECT_GE(per_surface[1], 6);   // floor
  EXPECT_GE(per_surface[2], 6);   // ceiling
  for (auto& e : errors) {
    std::sort(e.begin(), e.end());
    EXPECT_LT(e[e.size() / 2], 0.06);
  }
  std::printf("marker error: median %.3f, worst %.3f px; with noise %.3f, %.3f (%d/%d/%d)\n",
              errors[0][errors[0].size() / 2], errors[0].back(), errors[1][errors[1].size() / 2],
              errors[1].back(), per_surface[0], per_surface[1], per_surface[2]);
}

// The same with a distorted camera (EuRoC cam0-like radial-tangential coefficients): the
// renderer goes through the camera model, whatever it is.
TEST(Renderer, MarkersFollowTheDistortionModel) {
  const Fixture& f = fixture();
  const PinholeRadtan euroc(
      752, 480,
      {458.654, 457.296, 367.215, 248.375, -0.28340811, 0.07395907, 0.00019359, 1.76187114e-05});
  const Pose3 T_w_c = cameraPose(f.scenario, secondsToNs(13.7));
  Scene scene = f.scene;
  const auto markers = placeMarkers(&scene, euroc, T_w_c);
  ASSERT_GE(markers.size(), 10u);
  RenderOptions o;
  o.noise_sigma = 0.0;
  const GrayImage img = Renderer(euroc, o).render(scene, T_w_c);
  const PinholeRadtan ideal_camera(752, 480, {458.654, 457.296, 367.215, 248.375});
  double worst = 0.0, largest_distortion = 0.0;
  for (const auto& [m, surface] : markers) {
    ProjectionStatus st;
    const Vec2 truth = projectWorld(euroc, T_w_c, m, &st);
    ASSERT_EQ(st, ProjectionStatus::kOk);
    const double err = markerError(img, truth);
    worst = std::max(worst, err);
    EXPECT_LT(err, 0.15) << toString(surface) << " marker seen at " << truth.transpose();
    Vec2 ideal;  // where an undistorted camera would see it
    ideal_camera.project(T_w_c.inverse() * m, &ideal);
    largest_distortion = std::max(largest_distortion, (ideal - truth).norm());
  }
  EXPECT_GT(largest_distortion, 5.0);  // so a renderer ignoring the distortion would fail
  std::printf("distorted camera: worst marker error %.3f px (distortion up to %.1f px)\n", worst,
              largest_distortion);
}

// The renderer integrates each pixel's area, so in a fronto-parallel view the sum of the
// normalised grey levels across an edge measures its position without any estimator bias:
// the edges of a marker pass through camera.project of its centre, on every surface and at
// any sub-pixel phase, to within the sampling lattice's resolution (1 / (2N) px).
TEST(Renderer, EdgesLieExactlyOnTheProjection) {
  const Fixture& f = fixture();
  const double R = f.scene.params().room_radius;
  // A 64x48 window of the scenario's camera around its principal point (fast to render).
  const PinholeRadtan camera(64, 48, {f.params.focal, f.params.focal, 32.0, 24.0});
  for (int spp : {21, 89}) {
    RenderOptions o;
    o.noise_sigma = 0.0;
    o.samples_per_pixel = spp;
    const Renderer renderer(camera, o);
    double worst = 0.0;
    for (Surface surface : {Surface::kFloor, Surface::kCeiling, Surface::kWall}) {
      Scene scene = f.scene;
      Mat3 R_w_c;
      Vec3 m, offset;  // offset: camera - marker
      double depth = 0.0;
      if (surface == Surface::kWall) {
        const double phi = 0.3, s = std::sin(phi), c = std::cos(phi);
        m = scene.addMarker(surface, Vec2(R * phi, 2.0), 0.2);
        R_w_c << s, 0, c, -c, 0, s, 0, -1, 0;  // looking out at the wall, level
        depth = 4.0;
        offset = -depth * Vec3(c, s, 0);
      } else if (surface == Surface::kFloor) {
        m = scene.addMarker(surface, Vec2(-3.1, 2.2), 0.1);
        R_w_c << 1, 0, 0, 0, -1, 0, 0, 0, -1;  // looking down
        depth = 1.5;
        offset = Vec3(0, 0, depth);
      } else {
        m = scene.addMarker(surface, Vec2(1.4, 4.05), 0.1);
        R_w_c << 1, 0, 0, 0, 1, 0, 0, 0, 1;  // looking up
        depth = 2.0;
        offset = Vec3(0, 0, -depth);
      }
      for (const Vec2& phase : {Vec2(0.0, 0.0), Vec2(0.17, 0.5), Vec2(0.33, 0.71), Vec2(0.5, 0.05),
                                Vec2(0.71, 0.29), Vec2(0.93, 0.88)}) {
        // Moving the camera by -phase (in pixels at the marker's depth) moves the marker by
        // +phase in the image.
        const Vec3 shift = R_w_c * Vec3(phase.x(), phase.y(), 0.0) * depth / f.params.focal;
        const Pose3 T_w_c(SO3::fromMatrix(R_w_c), m + offset - shift);
        ProjectionStatus st;
        const Vec2 uv = projectWorld(camera, T_w_c, m, &st);
        ASSERT_EQ(st, ProjectionStatus::kOk);
        ASSERT_LT((uv - Vec2(32.0, 24.0) - phase).norm(), 1e-6);
        const std::vector<float> img = renderer.renderIntensities(scene, T_w_c);
        const auto I = [&](int x, int y) { return img[static_cast<std::size_t>(y) * 64 + x]; };
        const int u0 = static_cast<int>(std::lround(uv.x())),
                  v0 = static_cast<int>(std::lround(uv.y()));
        // The vertical edge, on the row 6 px above the centre.
        const double left = I(u0 - 8, v0 - 6), right = I(u0 + 8, v0 - 6);
        ASSERT_GT(std::abs(left - right), 100.0);
        double sum = 0.0;
        for (int x = u0 - 6; x <= u0 + 6; ++x) sum += (I(x, v0 - 6) - right) / (left - right);
        const double u_edge = u0 - 6 - 0.5 + sum;
        // The horizontal edge, on the column 6 px left of the centre.
        const double top = I(u0 - 6, v0 - 8), bottom = I(u0 - 6, v0 + 8);
        ASSERT_GT(std::abs(top - bottom), 100.0);
        sum = 0.0;
        for (int y = v0 - 6; y <= v0 + 6; ++y) sum += (I(u0 - 6, y) - bottom) / (top - bottom);
        const double v_edge = v0 - 6 - 0.5 + sum;
        const double tol = 0.5 / spp + 2e-3;
        EXPECT_NEAR(u_edge, uv.x(), tol) << toString(surface) << " phase " << phase.transpose();
        EXPECT_NEAR(v_edge, uv.y(), tol) << toString(surface) << " phase " << phase.transpose();
        worst = std::max({worst, std::abs(u_edge - uv.x()), std::abs(v_edge - uv.y())});
      }
    }
    std::printf("%d samples per pixel: edges within %.4f px of the projection\n", spp, worst);
  }
}

// The pixel convention: a marker on the optical axis of a camera looking straight down
// projects to (cx, cy) = (376, 240), an integer, and the image is point-symmetric about the
// centre of pixel (376, 240), whose column and row lie exactly on the marker's edges. (With
// an even number of samples, none of which falls on the pixel centre.)
TEST(Renderer, PixelCentresAreAtIntegerCoordinates) {
  const Fixture& f = fixture();
  Scene scene = f.scene;
  const Vec3 m = scene.addMarker(Surface::kFloor, Vec2(2.003, -1.517), 0.1);
  EXPECT_LT((m - Vec3(2.0, -1.5, 0.0)).norm(), 1e-9);  // on the 5 cm texture grid
  Mat3 R;
  R << 1, 0, 0, 0, -1, 0, 0, 0, -1;  // z down, x along world x
  const Pose3 T_w_c(SO3::fromMatrix(R), m + Vec3(0, 0, 1.5));
  ProjectionStatus st;
  const Vec2 uv = projectWorld(f.camera, T_w_c, m, &st);
  ASSERT_EQ(st, ProjectionStatus::kOk);
  EXPECT_NEAR(uv.x(), 376.0, 1e-9);
  EXPECT_NEAR(uv.y(), 240.0, 1e-9);
  RenderOptions o;
  o.noise_sigma = 0.0;
  o.samples_per_pixel = 34;
  const std::vector<float> img = Renderer(f.camera, o).renderIntensities(scene, T_w_c);
  const auto I = [&](int x, int y) { return img[static_cast<std::size_t>(y) * 752 + x]; };
  for (int dy = -25; dy <= 25; ++dy) {
    for (int dx = -25; dx <= 25; ++dx) {
      ASSERT_NEAR(I(376 + dx, 240 + dy), I(376 - dx, 240 - dy), 1e-3) << dx << "," << dy;
    }
  }
  // 0.1 m squares at 1.5 m: 30 px; world y is image -y, so texture rows flip.
  EXPECT_NEAR(I(366, 250), 20.0f, 1e-3);   // x < 0, world y < 0 (texture row below r): dark
  EXPECT_NEAR(I(386, 230), 20.0f, 1e-3);   // x > 0, world y > 0: dark
  EXPECT_NEAR(I(386, 250), 235.0f, 1e-3);  // bright
  EXPECT_NEAR(I(376, 230), 127.5f, 1e-3);  // the edge runs through the pixel centre
  EXPECT_NEAR(I(366, 240), 127.5f, 1e-3);
  // The marker's outer edge, 30 px away, through the centre of pixel 406 (the texture
  // cell beyond it covers pixels 406 to 421).
  EXPECT_NEAR(I(406, 250), 0.5f * (235.0f + I(408, 250)), 1e-3);
}

// (b) intersect() back-projects a pixel to the 3D point that projects to it again.
TEST(Scene, IntersectInvertsTheProjection) {
  const Fixture& f = fixture();
  const Scene& scene = f.scene;
  const double R = scene.params().room_radius, H = scene.params().room_height;
  std::array<int, 3> seen{0, 0, 0};
  double worst = 0.0;
  for (double t_s : {0.0, 5.55, 21.0, 47.3, 79.95}) {
    const Pose3 T_w_c = cameraPose(f.scenario, secondsToNs(t_s));
    for (double v = 0.0; v <= 479.0; v += 479.0 / 12) {
      for (double u = 0.0; u <= 751.0; u += 751.0 / 16) {
        const Vec2 uv(u + 0.37, v + 0.21);
        const auto hit = scene.intersect(T_w_c.translation(), worldDirection(f.camera, T_w_c, uv));
        ASSERT_TRUE(hit);
        ++seen[static_cast<int>(hit->surface)];
        EXPECT_GT(hit->t, 0.5);
        const Vec2 back = projectWorld(f.camera, T_w_c, hit->point);
        worst = std::max(worst, (back - uv).norm());
        EXPECT_LT((back - uv).norm(), 1e-6);
        EXPECT_LT((scene.pointAt(hit->surface, hit->st) - hit->point).norm(), 1e-9);
        switch (hit->surface) {
          case Surface::kWall:
            EXPECT_NEAR(hit->point.head<2>().norm(), R, 1e-9);
            EXPECT_GE(hit->point.z(), -1e-9);
            EXPECT_LE(hit->point.z(), H + 1e-9);
            break;
          case Surface::kFloor:
            EXPECT_NEAR(hit->point.z(), 0.0, 1e-12);
            EXPECT_LE(hit->point.head<2>().norm(), R + 1e-9);
            break;
          case Surface::kCeiling:
            EXPECT_NEAR(hit->point.z(), H, 1e-12);
            EXPECT_LE(hit->point.head<2>().norm(), R + 1e-9);
            break;
        }
      }
    }
  }
  EXPECT_GT(seen[0], 100);
  EXPECT_GT(seen[1], 100);
  EXPECT_GT(seen[2], 50);
  std::printf("worst round trip %.3g px\n", worst);

  // Every direction from inside hits; from outside, or with no direction, nothing does.
  std::mt19937_64 rng(3);
  std::normal_distribution<double> n01;
  for (int k = 0; k < 1000; ++k) {
    const Vec3 o(3.0 * n01(rng), 3.0 * n01(rng), 2.0 + 0.5 * n01(rng));
    if (!scene.contains(o)) continue;
    const Vec3 d = k < 3 ? Vec3::Unit(k) : normal3ZYX(rng, n01);
    const auto hit = scene.intersect(o, d);
    ASSERT_TRUE(hit);
    EXPECT_LT((scene.pointAt(hit->surface, hit->st) - hit->point).norm(), 1e-9);
  }
  EXPECT_FALSE(scene.intersect(Vec3(11, 0, 1), Vec3(-1, 0, 0)));
  EXPECT_FALSE(scene.intersect(Vec3(1, 0, -1), Vec3(0, 0, 1)));
  EXPECT_FALSE(scene.intersect(Vec3(1, 0, 1), Vec3::Zero()));
}

// (c) Same seeds, same bytes; the noise has the requested sigma and is white.
TEST(Renderer, DeterministicWithTheRequestedNoise) {
  const Fixture& f = fixture();
  const Pose3 T_w_c = cameraPose(f.scenario, secondsToNs(3.0));
  RenderOptions o;
  const GrayImage a = Renderer(f.camera, o).render(f.scene, T_w_c, 7);
  const Scene again(sceneParamsFor(f.params));
  EXPECT_EQ(Renderer(f.camera, o).render(again, T_w_c, 7).pixels, a.pixels);
  EXPECT_EQ(renderFrame(again, f.camera, T_w_c,
                        [&] {
                          RenderOptions p = o;
                          p.noise_seed = 7;
                          return p;
                        }())
                .pixels,
            a.pixels);
  EXPECT_NE(Renderer(f.camera, o).render(f.scene, T_w_c, 8).pixels, a.pixels);
  SceneParams other = sceneParamsFor(f.params);
  other.seed = 2;
  EXPECT_NE(Renderer(f.camera, o).render(Scene(other), T_w_c, 7).pixels, a.pixels);
  EXPECT_NE(frameNoiseSeed(1, 0), frameNoiseSeed(1, 1));
  EXPECT_NE(frameNoiseSeed(1, 0), frameNoiseSeed(2, 0));

  for (double sigma : {2.0, 5.0}) {
    RenderOptions clean, noisy;
    clean.noise_sigma = 0.0;
    noisy.noise_sigma = sigma;
    const GrayImage c = Renderer(f.camera, clean).render(f.scene, T_w_c);
    const GrayImage n = Renderer(f.camera, noisy).render(f.scene, T_w_c);
    double sum = 0, sum2 = 0, lag = 0;
    std::size_t count = 0;
    for (int y = 0; y < c.height; ++y) {
      for (int x = 0; x + 1 < c.width; ++x) {
        const double e = static_cast<double>(n.at(x, y)) - c.at(x, y);
        const double e1 = static_cast<double>(n.at(x + 1, y)) - c.at(x + 1, y);
        sum += e;
        sum2 += e * e;
        lag += e * e1;
        ++count;
      }
    }
    const double mean = sum / count, var = sum2 / count - mean * mean;
    EXPECT_NEAR(mean, 0.0, 0.02);
    EXPECT_NEAR(std::sqrt(var), std::sqrt(sigma * sigma + 1.0 / 12.0), 0.03 * sigma);
    EXPECT_LT(std::abs(lag / count) / var, 0.02);
  }
}

// The optional point-spread function keeps the mean and smooths; vignetting scales each
// pixel by the cos^4 of its bearing's angle to the optical axis.
TEST(Renderer, BlurAndVignetting) {
  const Fixture& f = fixture();
  const Pose3 T_w_c = cameraPose(f.scenario, secondsToNs(7.0));
  RenderOptions o;
  o.noise_sigma = 0.0;
  const std::vector<float> sharp = Renderer(f.camera, o).renderIntensities(f.scene, T_w_c);
  o.blur_sigma = 1.0;
  const std::vector<float> blurred = Renderer(f.camera, o).renderIntensities(f.scene, T_w_c);
  o.blur_sigma = 0.0;
  o.vignetting = 1.0;
  const std::vector<float> dark = Renderer(f.camera, o).renderIntensities(f.scene, T_w_c);
  double sum_sharp = 0, sum_blurred = 0, grad2_sharp = 0, grad2_blurred = 0;
  for (int y = 10; y < 470; ++y) {
    for (int x = 10; x < 742; ++x) {
      const std::size_t k = static_cast<std::size_t>(y) * 752 + x;
      sum_sharp += sharp[k];
      sum_blurred += blurred[k];
      grad2_sharp += std::pow(sharp[k + 1] - sharp[k], 2);  // gradient energy
      grad2_blurred += std::pow(blurred[k + 1] - blurred[k], 2);
    }
  }
  EXPECT_NEAR(sum_blurred / sum_sharp, 1.0, 1e-3);
  EXPECT_LT(grad2_blurred, 0.5 * grad2_sharp);
  for (const auto& [x, y] : {std::pair{0, 0}, std::pair{376, 240}, std::pair{751, 100}}) {
    const double x_n = (x - 376.0) / 450.0, y_n = (y - 240.0) / 450.0;
    const double cos2 = 1.0 / (1.0 + x_n * x_n + y_n * y_n);
    const std::size_t k = static_cast<std::size_t>(y) * 752 + x;
    EXPECT_NEAR(dark[k], sharp[k] * cos2 * cos2, 1e-3) << x << "," << y;
  }
}

// (d) Enough well-spread Shi-Tomasi corners along the whole trajectory, and pyramidal KLT
// between consecutive frames lands on the true reprojection of each corner.
TEST(Renderer, TextureIsTrackable) {
  const Fixture& f = fixture();
  const Renderer renderer(f.camera);
  constexpr int kCols = 8, kRows = 5;
  std::vector<double> errors;
  std::size_t detected = 0, tracked = 0;
  for (int k = 0; k < 6; ++k) {
    const Timestamp t0 = secondsToNs(13.0 * k + 1.05);
    const Timestamp t1 = t0 + 50'000'000;  // the next frame at 20 Hz
    const Pose3 T0 = cameraPose(f.scenario, t0), T1 = cameraPose(f.scenario, t1);
    const GrayImage a = renderer.render(f.scene, T0, frameNoiseSeed(1, 2 * k));
    const GrayImage b = renderer.render(f.scene, T1, frameNoiseSeed(1, 2 * k + 1));
    std::vector<cv::Point2f> corners;
    cv::goodFeaturesToTrack(toMat(a), corners, 0, 0.02, 10);  // no cap: all that pass
    std::array<int, kCols * kRows> cells{};
    for (const auto& c : corners) {
      ++cells[static_cast<std::size_t>(std::min(kRows - 1, static_cast<int>(c.y * kRows / 480)) *
                                           kCols +
                                       std::min(kCols - 1, static_cast<int>(c.x * kCols / 752)))];
    }
    const auto occupied = std::count_if(cells.begin(), cells.end(), [](int n) { return n >= 3; });
    EXPECT_GE(corners.size(), 600u) << "frame at " << nsToSeconds(t0) << " s";
    EXPECT_GE(occupied, kCols * kRows - 1) << "frame at " << nsToSeconds(t0) << " s";

    std::vector<cv::Point2f> next;
    std::vector<unsigned char> status;
    std::vector<float> err;
    cv::calcOpticalFlowPyrLK(toMat(a), toMat(b), corners, next, status, err, cv::Size(21, 21), 3);
    for (std::size_t i = 0; i < corners.size(); ++i) {
      const Vec2 uv0(corners[i].x, corners[i].y);
      const auto hit = f.scene.intersect(T0.translation(), worldDirection(f.camera, T0, uv0));
      ASSERT_TRUE(hit);
      ProjectionStatus st;
      const Vec2 truth = projectWorld(f.camera, T1, hit->point, &st);
      if (st != ProjectionStatus::kOk || truth.x() < 10 || truth.y() < 10 || truth.x() > 741 ||
          truth.y() > 469) {
        continue;
      }
      ++detected;
      if (!status[i]) continue;
      ++tracked;
      errors.push_back((Vec2(next[i].x, next[i].y) - truth).norm());
    }
  }
  ASSERT_FALSE(errors.empty());
  std::sort(errors.begin(), errors.end());
  const double median = errors[errors.size() / 2], p90 = errors[errors.size() * 9 / 10];
  std::printf("KLT against truth: %zu of %zu tracked, median %.3f px, 90%% %.3f px\n", tracked,
              detected, median, p90);
  EXPECT_GE(static_cast<double>(tracked), 0.97 * static_cast<double>(detected));
  EXPECT_LT(median, 0.15);
  EXPECT_LT(p90, 0.35);
}

// (e) PNG files round-trip bit for bit; bad files are InputErrors that name them.
TEST(ImageIo, PngRoundTripAndErrors) {
  testing::TempDir dir;
  GrayImage img(37, 23);
  std::mt19937 rng(5);
  for (auto& p : img.pixels) p = static_cast<std::uint8_t>(rng());
  const std::string path = (dir.path() / "a/b/img.png").string();
  writeGrayPng(path, img);
  const GrayImage back = readGrayImage(path);
  EXPECT_EQ(back.width, 37);
  EXPECT_EQ(back.height, 23);
  EXPECT_EQ(back.pixels, img.pixels);
  std::size_t files = 0;
  for ([[maybe_unused]] const auto& e : std::filesystem::directory_iterator(dir.path() / "a/b")) {
    ++files;
  }
  EXPECT_EQ(files, 1u);  // no temporary left behind

  const auto expectInputError = [](const std::string& p, const std::string& what) {
    try {
      readGrayImage(p);
      ADD_FAILURE() << "no error for " << p;
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find(p), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find(what), std::string::npos) << e.what();
    }
  };
  expectInputError((dir.path() / "missing.png").string(), "no such");
  expectInputError(dir.write("corrupt.png", "this is not a PNG file"), "not a decodable image");
  std::ifstream in(path, std::ios::binary);
  const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  expectInputError(dir.write("truncated.png", bytes.substr(0, bytes.size() / 2)),
                   "not a decodable image");
  expectInputError(dir.write("empty.png", ""), "empty");
  expectInputError(dir.path().string(), "not a regular file");
  EXPECT_THROW(writeGrayPng((dir.path() / "corrupt.png/x.png").string(), img), InputError);
}

using testing::CliResult;
using testing::runCli;

// (f) `mvio simulate --render` writes cam0/data/<t_ns>.png for every frame and data.csv;
// each image is the library's render of that frame with the camera of sensor.yaml.
TEST(CliSimulate, RendersTheImagesInTheEurocLayout) {
  testing::TempDir dir;
  const std::string out = (dir.path() / "seq").string();
  const CliResult r =
      runCli(fmt::format("simulate --render --duration 1 --render-noise 1.5 --out '{}'", out));
  ASSERT_EQ(r.status, 0) << r.out;
  const auto cam0 = dir.path() / "seq/mav0/cam0";
  std::size_t pngs = 0;
  for (const auto& e : std::filesystem::directory_iterator(cam0 / "data")) {
    EXPECT_EQ(e.path().extension(), ".png") << e.path();
    ++pngs;
  }
  EXPECT_EQ(pngs, 21u);
  std::ifstream csv(cam0 / "data.csv");
  std::string line;
  ASSERT_TRUE(std::getline(csv, line));
  EXPECT_EQ(line, "#timestamp [ns],filename");
  std::vector<std::pair<Timestamp, std::string>> rows;
  while (std::getline(csv, line)) {
    const auto comma = line.find(',');
    ASSERT_NE(comma, std::string::npos) << line;
    rows.emplace_back(std::stoll(line.substr(0, comma)), line.substr(comma + 1));
  }
  ASSERT_EQ(rows.size(), 21u);
  for (std::size_t k = 0; k < rows.size(); ++k) {
    EXPECT_EQ(rows[k].first, static_cast<Timestamp>(k) * 50'000'000);
    EXPECT_EQ(rows[k].second, fmt::format("{}.png", rows[k].first));
    EXPECT_TRUE(std::filesystem::exists(cam0 / "data" / rows[k].second));
  }
  std::ifstream yaml_in(cam0 / "sensor.yaml");
  std::stringstream yaml;
  yaml << yaml_in.rdbuf();
  EXPECT_NE(yaml.str().find("resolution: [752, 480]"), std::string::npos) << yaml.str();
  EXPECT_NE(yaml.str().find("intrinsics: [450, 450, 376, 240]"), std::string::npos);
  EXPECT_NE(yaml.str().find("distortion_coefficients: [0.0, 0.0, 0.0, 0.0]"), std::string::npos);

  // Frame 7 is the library's render of the scenario's camera at t = 0.35 s.
  VioScenarioParams sp;
  sp.duration_s = 1.0;
  const VioScenario sc = makeVioScenario(sp);
  RenderOptions o;
  o.noise_sigma = 1.5;
  const GrayImage expected = Renderer(scenarioCamera(sp), o)
                                 .render(Scene(sceneParamsFor(sp)), cameraPose(sc, rows[7].first),
                                         frameNoiseSeed(sp.seed, 7));
  const GrayImage written = readGrayImage((cam0 / "data" / rows[7].second).string());
  EXPECT_EQ(written.width, 752);
  EXPECT_EQ(written.height, 480);
  EXPECT_EQ(written.pixels, expected.pixels);
}

}  // namespace
}  // namespace mvio::sim
