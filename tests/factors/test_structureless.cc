// The structureless vision factor (Knowl 6): its normal equations are the Schur complement
// of the landmark, its cost is the reprojection cost minimised over the landmark, its
// Jacobians match numerical differences, degenerate landmarks contribute nothing, and it
// recovers a perturbed pose in a solve.
#include <gtest/gtest.h>

#include <mvio/factors/imu_factor.h>
#include <mvio/factors/structureless_vision_factor.h>
#include <mvio/graph/batch_solver.h>

#include "testing/numerical.h"

namespace mvio {
namespace {

Key X(int i) { return symbol('x', static_cast<std::uint64_t>(i)); }

// EuRoC's cam0 extrinsic (camera to body).
Pose3 eurocTbc() {
  Mat3 R;
  R << 0.0148655429818, -0.999880929698, 0.00414029679422, 0.999557249008, 0.0149672133247,
      0.025715529948, -0.0257744366974, 0.00375618835797, 0.999660727178;
  return Pose3(SO3::projected(R), Vec3(-0.0216401454975, -0.064676986768, 0.00981073058949));
}

constexpr double kSigma = 1.0 / 450.0;  // 1 pixel at f = 450

// n body poses moving sideways in front of landmarks near the world origin, with the
// camera (through T_b_c) looking along world +x.
struct Scene {
  Values poses;
  std::vector<Key> keys;
  std::vector<Pose3> T_w_b;
};

Scene scene(int n, testing::Random& rng) {
  Scene s;
  const Pose3 Tbc = eurocTbc();
  // World from camera: camera z along world x, camera x along world -y.
  Mat3 R_wc;
  R_wc << 0, 0, 1, -1, 0, 0, 0, -1, 0;
  const SO3 R_wb = SO3::projected(R_wc) * Tbc.rotation().inverse();
  for (int i = 0; i < n; ++i) {
    const Pose3 T(R_wb * SO3::exp(rng.normal3(0.05)), Vec3(-4.0, 0.4 * i - 0.2 * n, 0.1 * i));
    s.T_w_b.push_back(T);
    s.keys.push_back(X(i));
    s.poses.insert(X(i), T);
  }
  return s;
}

std::vector<Vec2> observe(const Scene& s, const Vec3& p, testing::Random& rng, double noise) {
  std::vector<Vec2> xy;
  for (const Pose3& T : s.T_w_b) {
    const Pose3 Twc = T * eurocTbc();
    const Vec3 q = Twc.rotation().matrix().transpose() * (p - Twc.translation());
    xy.push_back(Vec2(q.x() / q.z(), q.y() / q.z()) + noise * rng.normal3().head<2>());
  }
  return xy;
}

TEST(StructurelessVisionFactor, NormalEquationsAreTheSchurComplementOfTheLandmark) {
  testing::Random rng(1);
  for (int n : {2, 3, 6}) {
    const Scene s = scene(n, rng);
    const StructurelessVisionFactor f(s.keys, observe(s, Vec3(0.5, 0.3, -0.2), rng, kSigma), kSigma,
                                      eurocTbc());
    std::vector<MatX> J;
    const VecX r = f.linearize(s.poses, &J);
    ASSERT_EQ(f.status(), TriangulationStatus::kValid);
    ASSERT_EQ(r.size(), 2 * n - 3);
    MatX A(r.size(), 6 * n);
    for (int i = 0; i < n; ++i) A.middleCols(6 * i, 6) = J[i];
    const auto L = f.linearizeFull(s.poses);
    const MatX EtE_inv = (L.E.transpose() * L.E).inverse();
    const MatX H_schur =
        L.F.transpose() * L.F - L.F.transpose() * L.E * EtE_inv * L.E.transpose() * L.F;
    const VecX g_schur =
        L.F.transpose() * L.e - L.F.transpose() * L.E * EtE_inv * L.E.transpose() * L.e;
    EXPECT_LT((A.transpose() * A - H_schur).norm(), 1e-8 * H_schur.norm()) << n;
    EXPECT_LT((A.transpose() * r - g_schur).norm(), 1e-8 * std::max(1.0, g_schur.norm())) << n;
    // The closed-form information equals it too (and the default A^T A of the base class).
    MatX H;
    VecX g;
    ASSERT_TRUE(f.linearizeHessian(s.poses, &H, &g));
    EXPECT_LT((H - H_schur).norm(), 1e-8 * H_schur.norm()) << n;
    EXPECT_LT((g + g_schur).norm(), 1e-8 * std::max(1.0, g_schur.norm())) << n;
    MatX H0;
    VecX g0;
    ASSERT_TRUE(f.Factor::linearizeHessian(s.poses, &H0, &g0));
    EXPECT_LT((H - H0).norm(), 1e-8 * H0.norm()) << n;
  }
}

TEST(StructurelessVisionFactor, CostEqualsTheReprojectionCostMinimisedOverTheLandmark) {
  testing::Random rng(2);
  const Scene s = scene(5, rng);
  const Vec3 p(0.5, -0.4, 0.3);
  const auto xy = observe(s, p, rng, 2 * kSigma);
  TriangulationOptions loose;  // 2 px noise: keep every observation
  loose.max_reprojection_error = 20 * kSigma;
  const StructurelessVisionFactor f(s.keys, xy, kSigma, eurocTbc(), loose);
  const double factor_cost = f.error(s.poses);
  // Brute force: the full reprojection cost as a function of the landmark, minimised by
  // many Gauss-Newton steps from the true point.
  const auto full = [&](const Vec3& x) {
    double c = 0;
    for (std::size_t i = 0; i < xy.size(); ++i) {
      const Pose3 Twc = s.T_w_b[i] * eurocTbc();
      const Vec3 q = Twc.rotation().matrix().transpose() * (x - Twc.translation());
      c += 0.5 * ((Vec2(q.x() / q.z(), q.y() / q.z()) - xy[i]) / kSigma).squaredNorm();
    }
    return c;
  };
  // Newton with central-difference gradient and Hessian.
  Vec3 best = p;
  const auto grad = [&](const Vec3& x) {
    Vec3 g;
    for (int a = 0; a < 3; ++a) {
      Vec3 e = Vec3::Zero();
      e[a] = 1e-7;
      g[a] = (full(x + e) - full(x - e)) / 2e-7;
    }
    return g;
  };
  for (int it = 0; it < 30; ++it) {
    Mat3 H;
    for (int a = 0; a < 3; ++a) {
      Vec3 e = Vec3::Zero();
      e[a] = 1e-5;
      H.col(a) = (grad(best + e) - grad(best - e)) / 2e-5;
    }
    best -= H.ldlt().solve(grad(best));
  }
  EXPECT_NEAR(factor_cost, full(best), 1e-6 * full(best));
  EXPECT_LT(std::abs(factor_cost - full(f.lastTriangulation().p_w)), 1e-9 * factor_cost);
  EXPECT_GT(factor_cost, 0.1);  // noisy: a real cost, not a trivial zero
}

TEST(StructurelessVisionFactor, JacobiansMatchNumericalDifferences) {
  testing::Random rng(3);
  for (int trial = 0; trial < 20; ++trial) {
    const Scene s = scene(4, rng);
    const Vec3 p = Vec3(0.0, 0.0, 0.0) + rng.normal3(0.5);
    const StructurelessVisionFactor f(s.keys, observe(s, p, rng, kSigma), kSigma, eurocTbc());
    const auto L = f.linearizeFull(s.poses);
    ASSERT_TRUE(L.landmark.valid());
    // F and E: derivatives of the stacked whitened errors at a fixed landmark.
    const auto errors = [&](const Values& x, const Vec3& pt) -> VecX {
      VecX e(8);
      for (int i = 0; i < 4; ++i) {
        const Pose3 Twc = x.at<Pose3>(X(i)) * eurocTbc();
        const Vec3 q = Twc.rotation().matrix().transpose() * (pt - Twc.translation());
        e.segment<2>(2 * i) = Vec2(q.x() / q.z(), q.y() / q.z()) / kSigma;
      }
      return e;
    };
    EXPECT_TRUE(testing::jacobianNear(
        L.E,
        testing::numericalJacobian([&](const Vec3& pt) { return errors(s.poses, pt); },
                                   L.landmark.p_w),
        1e-6, 1.0));
    for (int i = 0; i < 4; ++i) {
      const auto fi = [&](const Pose3& T) {
        Values x = s.poses;
        x.update(X(i), T);
        return errors(x, L.landmark.p_w);
      };
      EXPECT_TRUE(testing::jacobianNear(L.F.middleCols(6 * i, 6),
                                        testing::numericalJacobian(fi, s.T_w_b[i]), 1e-6, 1.0))
          << i;
    }
    // The gradient of the factor's cost (the landmark re-triangulated at every evaluation)
    // equals J^T r (envelope theorem: at the optimal landmark E^T e = 0).
    std::vector<MatX> J;
    const VecX r = f.linearize(s.poses, &J);
    for (int i = 0; i < 4; ++i) {
      const auto cost = [&](const Pose3& T) {
        Values x = s.poses;
        x.update(X(i), T);
        return f.error(x);
      };
      Vec6 num;
      for (int d = 0; d < 6; ++d) {
        Vec6 e = Vec6::Zero();
        e[d] = 1e-6;
        num[d] = (cost(s.T_w_b[i].retract(e)) - cost(s.T_w_b[i].retract(-e))) / 2e-6;
      }
      const VecX ana = J[i].transpose() * r;
      EXPECT_LT((num - ana).norm(), 1e-5 * std::max(1.0, ana.norm())) << i;
    }
  }
}

TEST(StructurelessVisionFactor, ADegenerateLandmarkContributesNothing) {
  testing::Random rng(4);
  Scene s = scene(3, rng);
  // All poses at one place (pure rotation): no parallax.
  for (int i = 0; i < 3; ++i) {
    s.T_w_b[i] = Pose3(s.T_w_b[i].rotation(), Vec3(-4, 0, 0));
    s.poses.update(X(i), s.T_w_b[i]);
  }
  const StructurelessVisionFactor f(s.keys, observe(s, Vec3(0.2, 0.1, 0.0), rng, 0.0), kSigma,
                                    eurocTbc());
  std::vector<MatX> J;
  const VecX r = f.linearize(s.poses, &J);
  EXPECT_EQ(f.status(), TriangulationStatus::kDegenerate);
  EXPECT_EQ(r, VecX::Zero(3));
  for (const MatX& b : J) EXPECT_EQ(b, MatX::Zero(3, 6));
  EXPECT_EQ(f.error(s.poses), 0.0);
}

TEST(StructurelessVisionFactor, RecoversAPerturbedPoseInASolve) {
  testing::Random rng(5);
  const Scene s = scene(3, rng);
  FactorGraph g;
  // Two poses fixed by strong priors; the third free, with 30 landmarks seen by all three.
  for (int i = 0; i < 2; ++i)
    g.emplace<PriorFactor<Pose3>>(X(i), s.T_w_b[i], NoiseModel::isotropic(6, 1e-6));
  for (int l = 0; l < 30; ++l) {
    const Vec3 p = rng.normal3(1.0);
    g.emplace<StructurelessVisionFactor>(s.keys, observe(s, p, rng, 0.0), kSigma, eurocTbc());
  }
  Values x = s.poses;
  x.update(X(2), s.T_w_b[2].retract((Vec6() << 0.01, -0.01, 0.01, 0.05, 0.05, -0.05).finished()));
  const BatchSummary sum = optimize(g, x);
  EXPECT_TRUE(sum.usable()) << sum.report();
  EXPECT_LT(s.T_w_b[2].local(x.at<Pose3>(X(2))).norm(), 1e-6);
  EXPECT_LT(sum.final_cost, 1e-8);
}

}  // namespace
}  // namespace mvio
