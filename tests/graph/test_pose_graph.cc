// Random SE(3) pose graphs with loop closures (200+ poses): the batch solver reaches the
// optimum of an independent dense reference, and iSAM2 fed pose by pose reaches the batch
// optimum.
#include <map>

#include <gtest/gtest.h>

#include <mvio/factors/imu_factor.h>
#include <mvio/graph/batch_solver.h>
#include <mvio/graph/isam2.h>

#include "testing/numerical.h"
#include "testing/solver_reference.h"

namespace mvio {
namespace {

Key X(int i) { return symbol('x', static_cast<std::uint64_t>(i)); }

struct PoseGraph {
  std::vector<FactorGraph> factors;  // per pose, the factors arriving with it
  std::vector<Values> initial;
  FactorGraph all;
  Values all_initial;
};

// A random walk of `n` poses (steps of about 1 m and 0.2 rad), odometry between consecutive
// poses, loop closures from every 10th pose to a random earlier one, noisy measurements,
// and an initial estimate obtained by chaining the noisy odometry (so it drifts).
PoseGraph randomPoseGraph(int n, std::uint64_t seed) {
  testing::Random rng(seed);
  std::vector<Pose3> truth{Pose3()};
  for (int i = 1; i < n; ++i) {
    // The translation drawn first (the order g++ chose for the unsequenced arguments): the
    // same graph with every compiler.
    const Vec3 dt = rng.normal3(0.1);
    const Vec3 dphi = rng.normal3(0.2);
    truth.push_back(truth.back() * Pose3(SO3::exp(dphi), Vec3(1.0, 0.0, 0.0) + dt));
  }
  const NoiseModel noise =
      NoiseModel::diagonal((VecX(6) << 0.01, 0.01, 0.01, 0.05, 0.05, 0.05).finished());
  const auto noisy = [&](const Pose3& Z) {
    return Z.retract((Vec6() << rng.normal3(0.01), rng.normal3(0.05)).finished());
  };
  PoseGraph g;
  g.factors.resize(n);
  g.initial.resize(n);
  g.factors[0].emplace<PriorFactor<Pose3>>(X(0), truth[0], NoiseModel::isotropic(6, 1e-3));
  g.initial[0].insert(X(0), truth[0]);
  Pose3 chained = truth[0];
  for (int i = 1; i < n; ++i) {
    const Pose3 odo = noisy(truth[i - 1].inverse() * truth[i]);
    g.factors[i].emplace<PoseBetweenFactor>(X(i - 1), X(i), odo, noise);
    chained = chained * odo;
    g.initial[i].insert(X(i), chained);
    if (i % 10 == 0 && i > 10) {
      const int j = static_cast<int>(rng.uniform(0, i - 5));
      g.factors[i].emplace<PoseBetweenFactor>(X(j), X(i), noisy(truth[j].inverse() * truth[i]),
                                              noise);
    }
  }
  for (int i = 0; i < n; ++i) {
    for (const auto& f : g.factors[i].factors()) g.all.add(f);
    g.all_initial.insertAll(g.initial[i]);
  }
  return g;
}

TEST(PoseGraph, BatchReachesTheDenseReferenceOptimum) {
  const PoseGraph g = randomPoseGraph(200, 3);
  Values x = g.all_initial;
  const BatchSummary s = optimize(g.all, x, testing::tightBatchParams());
  std::cout << s.report();
  ASSERT_EQ(s.termination, SolverTermination::kConverged) << s.report();
  // The drifted start was far off; at the optimum the cost is about half the number of
  // redundant residuals (chi-square): 6 * (199 odometry + 18 loops + 1 prior) - 6 * 200.
  EXPECT_LT(s.final_cost, 0.01 * s.initial_cost);
  EXPECT_NEAR(s.final_cost, 0.5 * 6 * (199 + 18 + 1 - 200), 30.0);
  const Values ref = testing::denseGaussNewton(g.all, g.all_initial, 30);
  EXPECT_LT(testing::maxDifference(x, ref), 1e-6);
  EXPECT_NEAR(s.final_cost, g.all.error(ref), 1e-8 * s.final_cost);
}

TEST(PoseGraph, Isam2FedPoseByPoseReachesTheBatchOptimum) {
  const PoseGraph g = randomPoseGraph(250, 5);
  Values batch = g.all_initial;
  ASSERT_EQ(optimize(g.all, batch, testing::tightBatchParams()).termination,
            SolverTermination::kConverged);

  Isam2Params p;
  p.relinearize_threshold = 0.01;
  p.relinearize_skip = 1;
  Isam2 isam(p);
  for (std::size_t i = 0; i < g.factors.size(); ++i) {
    const Isam2Result r = isam.update(g.factors[i], g.initial[i]);
    ASSERT_TRUE(r.ok()) << r.message;
  }
  // Variables whose step stays below the 0.01 threshold keep their linearisation point: the
  // estimate then differs from the optimum by about the nonlinearity over such steps
  // (measured 6e-4); a lost loop closure or a wrong elimination would be metres off.
  for (int k = 0; k < 10; ++k) ASSERT_TRUE(isam.update().ok());
  const double diff = testing::maxDifference(isam.calculateEstimate(), batch);
  std::cout << "max |iSAM2 - batch| on the pose graph, threshold 0.01: " << diff << '\n';
  EXPECT_LT(diff, 2e-3);
  // Relinearising everything that moved converges to the batch optimum.
  isam.setParams(testing::exactIsam2Params());
  for (int k = 0; k < 10; ++k) ASSERT_TRUE(isam.update().ok());
  EXPECT_LT(testing::maxDifference(isam.calculateEstimate(), batch), 1e-6);
}

}  // namespace
}  // namespace mvio
