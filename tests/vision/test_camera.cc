// Camera models: projection Jacobians against central differences, project/unproject round
// trips over the whole image, and the statuses.
#include <gtest/gtest.h>

#include <mvio/vision/camera.h>

#include "testing/numerical.h"

namespace mvio {
namespace {

// EuRoC cam0 (MT9M034) and TUM-VI cam0 (512 px) calibrations.
PinholeRadtan euroc() {
  return PinholeRadtan(
      752, 480,
      {458.654, 457.296, 367.215, 248.375, -0.28340811, 0.07395907, 0.00019359, 1.76187114e-05});
}
Equidistant tumvi() {
  return Equidistant(512, 512,
                     {190.978, 190.973, 254.932, 256.897, 0.0034823894, 0.0007150348, -0.0020532361,
                      0.0002029367});
}

void checkModel(const CameraModel& cam, double max_angle) {
  testing::Random rng(4);
  int checked = 0;
  for (int i = 0; i < 2000; ++i) {
    // Random directions within the field of view, random depths.
    const double a = rng.uniform(0.0, max_angle), phi = rng.uniform(-M_PI, M_PI);
    const Vec3 dir(std::sin(a) * std::cos(phi), std::sin(a) * std::sin(phi), std::cos(a));
    const Vec3 p = rng.uniform(0.5, 20.0) * dir;
    Vec2 uv;
    MatRC<2, 3> J;
    const ProjectionStatus st = cam.project(p, &uv, &J);
    if (st != ProjectionStatus::kOk) continue;
    ++checked;
    const auto f = [&](const Vec3& q) -> VecX {
      Vec2 u;
      cam.project(q, &u);
      return u;
    };
    ASSERT_TRUE(testing::jacobianNear(J, testing::numericalJacobian(f, p, 1e-6), 1e-6, 1.0))
        << cam.name() << " at " << p.transpose();
    Vec3 b;
    ASSERT_EQ(cam.unproject(uv, &b), ProjectionStatus::kOk) << uv.transpose();
    EXPECT_LT((b - dir).norm(), 1e-9) << cam.name() << " at pixel " << uv.transpose();
  }
  EXPECT_GT(checked, 1000) << cam.name();
}

TEST(Camera, PinholeRadtanJacobiansAndRoundTrip) { checkModel(euroc(), 0.6); }
TEST(Camera, EquidistantJacobiansAndRoundTrip) { checkModel(tumvi(), 1.4); }

TEST(Camera, PointsOnTheOpticalAxisAndBehindTheCamera) {
  const PinholeRadtan p = euroc();
  const Equidistant e = tumvi();
  for (const CameraModel* cam :
       {static_cast<const CameraModel*>(&p), static_cast<const CameraModel*>(&e)}) {
    Vec2 uv;
    MatRC<2, 3> J;
    EXPECT_EQ(cam->project(Vec3(0, 0, 2), &uv, &J), ProjectionStatus::kOk);
    EXPECT_TRUE(J.allFinite());
    EXPECT_EQ(cam->project(Vec3(0.1, 0.2, -1.0), &uv), ProjectionStatus::kBehindCamera);
    EXPECT_EQ(cam->project(Vec3(0.1, 0.2, 0.0), &uv), ProjectionStatus::kBehindCamera);
    EXPECT_EQ(cam->project(Vec3(100, 0, 1), &uv), ProjectionStatus::kOutsideImage);
  }
  // On the axis the equidistant Jacobian is the limit of the general one.
  Vec2 uv;
  MatRC<2, 3> J0, J1;
  e.project(Vec3(0, 0, 2), &uv, &J0);
  e.project(Vec3(1e-7, 0, 2), &uv, &J1);
  EXPECT_LT((J0 - J1).norm(), 1e-4);
}

TEST(Camera, PinholeWithoutDistortionIsTheIdealModel) {
  const PinholeRadtan cam(640, 480, {500.0, 500.0, 320.0, 240.0});
  Vec2 uv;
  cam.project(Vec3(0.2, -0.1, 2.0), &uv);
  EXPECT_LT((uv - Vec2(370.0, 215.0)).norm(), 1e-12);
}

}  // namespace
}  // namespace mvio
