// The batch Gauss-Newton / Levenberg-Marquardt solver on an IMU chain built from the
// foundation's factors: the same optimum as an independent dense reference (numerical
// Jacobians, dense solve), and the documented statuses for singular and non-finite problems.
#include <map>

#include <gtest/gtest.h>

#include <mvio/factors/imu_factor.h>
#include <mvio/graph/batch_solver.h>
#include <mvio/sim/imu_simulator.h>

#include "testing/imu_chain.h"
#include "testing/numerical.h"
#include "testing/solver_reference.h"

namespace mvio {
namespace {

using testing::B;
using testing::V;
using testing::X;

struct Chain {
  FactorGraph graph;
  Values truth, initial;
};

Chain imuChain(int keyframes, bool with_prior) {
  testing::ChainOptions o;
  o.keyframes = keyframes;
  o.state_prior = with_prior;
  const testing::ImuChain c = testing::makeImuChain(o);
  return {c.allFactors(), c.truth, c.allInitial()};
}

TEST(BatchSolver, ImuChainReachesTheDenseReferenceOptimum) {
  Chain c = imuChain(8, true);
  const Values reference = testing::denseGaussNewton(c.graph, c.initial);
  for (auto method :
       {BatchParams::Method::kGaussNewton, BatchParams::Method::kLevenbergMarquardt}) {
    Values x = c.initial;
    BatchParams p;
    p.method = method;
    const BatchSummary s = optimize(c.graph, x, p);
    std::cout << s.report();
    EXPECT_EQ(s.termination, SolverTermination::kConverged) << s.report();
    EXPECT_LT(s.final_cost, s.initial_cost);
    EXPECT_NEAR(s.final_cost, c.graph.error(reference), 1e-9 * s.final_cost);
    EXPECT_LT(testing::maxDifference(x, reference), 1e-6);
    // And the estimate is near the truth (the measurements are noisy but informative).
    EXPECT_LT(x.localCoordinates(X(7), c.truth).norm(), 0.2);
  }
}

TEST(BatchSolver, ReportsAnUnconstrainedVariableByName) {
  Chain c = imuChain(3, false);
  // Without the state prior, velocities and biases are still tied by IMU factors, but drop
  // the pose priors too: absolute position and yaw are then free.
  FactorGraph g;
  for (const auto& f : c.graph.factors()) {
    if (!dynamic_cast<const PriorFactor<Pose3>*>(f.get())) g.add(f);
  }
  for (auto method :
       {BatchParams::Method::kGaussNewton, BatchParams::Method::kLevenbergMarquardt}) {
    Values x = c.initial;
    BatchParams p;
    p.method = method;
    const BatchSummary s = optimize(g, x, p);
    EXPECT_EQ(s.termination, SolverTermination::kRankDeficient) << s.report();
    EXPECT_NE(s.message.find("is not constrained"), std::string::npos) << s.message;
    EXPECT_FALSE(s.usable());
    EXPECT_TRUE(x.at<Pose3>(X(0)).translation().allFinite());
  }
}

TEST(BatchSolver, ReportsANonFiniteFactor) {
  FactorGraph g;
  g.emplace<PriorFactor<Vec3>>(V(0), Vec3(0.0, std::nan(""), 0.0), NoiseModel::isotropic(3, 1.0));
  Values x;
  x.insert(V(0), Vec3(1, 2, 3));
  const BatchSummary s = optimize(g, x);
  EXPECT_EQ(s.termination, SolverTermination::kNonFinite);
  EXPECT_NE(s.message.find("v0"), std::string::npos) << s.message;
  EXPECT_EQ(x.at<Vec3>(V(0)), Vec3(1, 2, 3));
}

TEST(BatchSolver, LinearProblemConvergesInOneGaussNewtonStep) {
  FactorGraph g;
  g.emplace<PriorFactor<Vec3>>(V(0), Vec3(1, 2, 3), NoiseModel::isotropic(3, 0.1));
  g.emplace<PriorFactor<Vec3>>(V(0), Vec3(3, 2, 1), NoiseModel::isotropic(3, 0.1));
  Values x;
  x.insert(V(0), Vec3(10, 10, 10));
  BatchParams p;
  p.method = BatchParams::Method::kGaussNewton;
  const BatchSummary s = optimize(g, x, p);
  EXPECT_EQ(s.termination, SolverTermination::kConverged);
  EXPECT_LT((x.at<Vec3>(V(0)) - Vec3(2, 2, 2)).norm(), 1e-12);
  EXPECT_LE(s.iterations, 2);
}

}  // namespace
}  // namespace mvio
