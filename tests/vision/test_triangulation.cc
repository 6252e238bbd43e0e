// Triangulation: exact on noise-free views, and each failure has its status.
#include <gtest/gtest.h>

#include <mvio/vision/triangulation.h>

#include "testing/numerical.h"

namespace mvio {
namespace {

// Cameras on a 2 m arc looking at the origin region, and the normalised observations of p.
struct Views {
  std::vector<Pose3> T_w_c;
  std::vector<Vec2> xy;
};

Views views(const Vec3& p, int n, testing::Random& rng, double noise = 0.0) {
  Views v;
  for (int i = 0; i < n; ++i) {
    const Vec3 c(2.0 * i / std::max(1, n - 1) - 1.0, rng.uniform(-0.3, 0.3), -5.0);
    // Look roughly along +z with a small random rotation.
    const Pose3 T(SO3::exp(rng.normal3(0.05)), c);
    const Vec3 q = T.rotation().matrix().transpose() * (p - c);
    v.T_w_c.push_back(T);
    v.xy.push_back(Vec2(q.x() / q.z(), q.y() / q.z()) + rng.normal3(noise).head<2>());
  }
  return v;
}

TEST(Triangulation, ExactOnNoiseFreeViews) {
  testing::Random rng(1);
  for (int n : {2, 3, 5, 10}) {
    for (int t = 0; t < 20; ++t) {
      const Vec3 p = rng.normal3(1.0);
      const Views v = views(p, n, rng);
      const TriangulationResult r = triangulate(v.T_w_c, v.xy);
      ASSERT_EQ(r.status, TriangulationStatus::kValid) << toString(r.status);
      EXPECT_LT((r.p_w - p).norm(), 1e-9);
      EXPECT_LT(r.max_reprojection_error, 1e-12);
    }
  }
}

TEST(Triangulation, RefinementReducesTheReprojectionErrorOfNoisyViews) {
  testing::Random rng(2);
  const Vec3 p(0.3, -0.2, 1.0);
  const Views v = views(p, 5, rng, 1.0 / 450.0);  // 1 pixel
  const TriangulationResult r = triangulate(v.T_w_c, v.xy);
  ASSERT_TRUE(r.valid());
  // Depth uncertainty at 5 m over a 2 m baseline with 1 px at f = 450: z^2 / (b f) = 2.8 cm.
  EXPECT_LT((r.p_w - p).norm(), 0.15);
  TriangulationOptions no_refine;
  no_refine.refinement_iterations = 0;
  const TriangulationResult linear = triangulate(v.T_w_c, v.xy, no_refine);
  // The refined point has a smaller total reprojection error than the linear one.
  const auto cost = [&](const Vec3& x) {
    double c = 0;
    for (std::size_t i = 0; i < v.xy.size(); ++i) {
      const Vec3 q = v.T_w_c[i].rotation().matrix().transpose() * (x - v.T_w_c[i].translation());
      c += (Vec2(q.x() / q.z(), q.y() / q.z()) - v.xy[i]).squaredNorm();
    }
    return c;
  };
  EXPECT_LE(cost(r.p_w), cost(linear.p_w));
}

TEST(Triangulation, StopsAtTheLeastSquaresPointOfNoisyLowParallaxViews) {
  // A far point seen over a short baseline with 1 px noise: Gauss-Newton converges only
  // linearly there, so the step tolerance decides where it stops. The point must match a
  // run taken to convergence (100 iterations, no tolerance) to far below its uncertainty.
  testing::Random rng(3);
  int checked = 0;
  for (int t = 0; t < 50; ++t) {
    const Vec3 p(rng.uniform(-2.0, 2.0), rng.uniform(-2.0, 2.0), rng.uniform(10.0, 30.0));
    Views v = views(p, 4, rng);  // the poses; the observations are drawn below
    for (Pose3& T : v.T_w_c) T = Pose3(T.rotation(), 0.2 * T.translation());  // 0.4 m baseline
    for (std::size_t i = 0; i < v.xy.size(); ++i) {  // observations for the shrunk baseline
      const Vec3 q = v.T_w_c[i].rotation().matrix().transpose() * (p - v.T_w_c[i].translation());
      v.xy[i] = Vec2(q.x() / q.z(), q.y() / q.z()) + rng.normal3(1.0 / 450.0).head<2>();
    }
    TriangulationOptions o;
    o.min_parallax_deg = 0.5;
    o.max_reprojection_error = 1.0;
    const TriangulationResult r = triangulate(v.T_w_c, v.xy, o);
    if (!r.valid()) continue;
    TriangulationOptions exact = o;
    exact.refinement_iterations = 100;
    exact.step_tolerance = 0.0;
    const TriangulationResult ref = triangulate(v.T_w_c, v.xy, exact);
    ASSERT_TRUE(ref.valid());
    const double distance = (ref.p_w - v.T_w_c[0].translation()).norm();
    // The depth uncertainty here is metres; the stopping point is within 1e-8 of the distance
    // (about 1e-10 with the default tolerance; a tolerance of 1e-3 gives 1e-6).
    EXPECT_LT((r.p_w - ref.p_w).norm(), 1e-8 * distance) << "trial " << t;
    ++checked;
  }
  EXPECT_GE(checked, 40);
}

TEST(Triangulation, EveryFailureHasItsStatus) {
  testing::Random rng(3);
  const Vec3 p(0.1, 0.2, 1.0);
  Views v = views(p, 3, rng);
  EXPECT_EQ(triangulate({v.T_w_c[0]}, {v.xy[0]}).status, TriangulationStatus::kTooFewViews);
  // Pure rotation: all cameras at one centre.
  Views rot = v;
  for (auto& T : rot.T_w_c) T = Pose3(T.rotation(), Vec3(0, 0, -5));
  for (std::size_t i = 0; i < rot.xy.size(); ++i) {
    const Vec3 q = rot.T_w_c[i].rotation().matrix().transpose() * (p - rot.T_w_c[i].translation());
    rot.xy[i] = Vec2(q.x() / q.z(), q.y() / q.z());
  }
  EXPECT_EQ(triangulate(rot.T_w_c, rot.xy).status, TriangulationStatus::kDegenerate);
  // A point behind the cameras: the observations of a point in front, mirrored.
  Views behind = views(Vec3(0.1, 0.2, -12.0), 3, rng);
  EXPECT_EQ(triangulate(behind.T_w_c, behind.xy).status, TriangulationStatus::kBehindCamera);
  // Too far (with the parallax check off, so that distance is what is tested).
  TriangulationOptions far;
  far.min_parallax_deg = 0.0;
  far.max_distance = 50.0;
  const Views distant = views(Vec3(0, 0, 200.0), 3, rng);
  EXPECT_EQ(triangulate(distant.T_w_c, distant.xy, far).status, TriangulationStatus::kTooFar);
  // One observation 20 pixels off.
  Views out = v;
  out.xy[1].x() += 20.0 / 450.0;
  EXPECT_EQ(triangulate(out.T_w_c, out.xy).status, TriangulationStatus::kOutlier);
}

}  // namespace
}  // namespace mvio
