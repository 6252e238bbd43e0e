// iSAM2 against batch optimisation of the same graph: with relinearisation at every step
// the incremental estimate equals the batch optimum; with threshold relinearisation it
// stays close; marginal covariances equal the inverse information; factor removal and the
// failure statuses.
#include <gtest/gtest.h>
#include <Eigen/Eigenvalues>

#include <mvio/graph/batch_solver.h>
#include <mvio/graph/isam2.h>

#include "testing/imu_chain.h"
#include "testing/solver_reference.h"

namespace mvio {
namespace {

using testing::B;
using testing::V;
using testing::X;

// The batch optimum of the factors given so far, from the same initial values.
Values batchOptimum(const FactorGraph& g, const Values& initial) {
  Values x = initial;
  const BatchSummary s = optimize(g, x, testing::tightBatchParams());
  EXPECT_EQ(s.termination, SolverTermination::kConverged) << s.report();
  return x;
}

// Runs empty updates (relinearise + solve) until the step is below tol.
void iterate(Isam2& isam, int max_steps, double tol) {
  for (int k = 0; k < max_steps; ++k) {
    double m = 0.0;
    isam.calculateEstimate().forEachKey([&](Key key) {
      m = std::max(m, isam.delta(key).size() ? isam.delta(key).cwiseAbs().maxCoeff() : 0.0);
    });
    if (m < tol) return;
    ASSERT_TRUE(isam.update().ok());
  }
}

TEST(Isam2, EqualsTheBatchOptimumAfterEveryUpdateWithFullRelinearization) {
  testing::ChainOptions o;
  o.keyframes = 12;
  o.links_back = 8;  // loops in the graph, so cliques have real separators
  const testing::ImuChain chain = testing::makeImuChain(o);
  const Isam2Params p = testing::exactIsam2Params();
  Isam2 isam(p);
  FactorGraph so_far;
  Values initial_so_far;
  for (int i = 0; i < o.keyframes; ++i) {
    const Isam2Result r = isam.update(chain.factors[i], chain.initial[i]);
    ASSERT_TRUE(r.ok()) << r.message;
    iterate(isam, 20, 1e-10);
    for (const auto& f : chain.factors[i].factors()) so_far.add(f);
    initial_so_far.insertAll(chain.initial[i]);
    const Values batch = batchOptimum(so_far, initial_so_far);
    EXPECT_LT(testing::maxDifference(isam.calculateEstimate(), batch), 1e-6)
        << "after keyframe " << i;
  }
  EXPECT_GT(isam.numCliques(), 1u);
}

// Every keyframe of the chain, one update each; fails naming the update that failed.
::testing::AssertionResult feedChain(Isam2& isam, const testing::ImuChain& chain) {
  for (std::size_t i = 0; i < chain.factors.size(); ++i) {
    const Isam2Result r = isam.update(chain.factors[i], chain.initial[i]);
    if (!r.ok()) return ::testing::AssertionFailure() << "update " << i << ": " << r.message;
  }
  return ::testing::AssertionSuccess();
}

// The dense Gauss-Newton step of all factors linearised at `theta`.
std::map<Key, VecX> denseStep(const FactorGraph& g, const Values& theta) {
  const testing::DenseSystem sys = testing::denseSystem(g, theta);
  const VecX d = sys.H.ldlt().solve(sys.g);
  std::map<Key, VecX> out;
  for (const auto& [k, o] : sys.offset) out[k] = d.segment(o, theta.dim(k));
  return out;
}

TEST(Isam2, IncrementalEliminationEqualsTheDenseSolveOfTheSameLinearization) {
  // Without relinearisation, each update re-eliminates only the top of the tree and reuses
  // the orphans' cached marginals; with a full back-substitution Delta must then equal the
  // dense solve of every factor linearised at Theta, after every update.
  testing::ChainOptions o;
  o.keyframes = 25;
  o.links_back = 8;
  const testing::ImuChain chain = testing::makeImuChain(o);
  Isam2Params p;
  p.enable_relinearization = false;
  p.wildfire_threshold = 0.0;
  Isam2 isam(p);
  int orphaned_updates = 0;
  for (int i = 0; i < o.keyframes; ++i) {
    const Isam2Result r = isam.update(chain.factors[i], chain.initial[i]);
    ASSERT_TRUE(r.ok()) << r.message;
    if (r.variables_reeliminated < static_cast<int>(isam.numVariables())) ++orphaned_updates;
    const auto expected = denseStep(isam.factors(), isam.linearizationPoint());
    for (const auto& [k, d] : expected) {
      EXPECT_LT((isam.delta(k) - d).norm(), 1e-8 * std::max(1.0, d.norm()))
          << keyToString(k) << " after keyframe " << i;
    }
  }
  // The test exercised partial re-elimination, not a batch re-solve every time.
  EXPECT_GT(orphaned_updates, o.keyframes / 2);
}

TEST(Isam2, StaysCloseToBatchWithThresholdRelinearization) {
  // Default thresholds (relinearise at 0.1, every 10 updates; wildfire 0.001): one update per
  // keyframe, no extra iterations, as the estimator runs it. The measured difference to the
  // batch optimum after 40 keyframes is printed; the bound below (2 cm / 0.01 rad / 0.02 m/s
  // in any component) is a fifth of the state's own uncertainty here, so the approximation
  // costs nothing measurable in accuracy.
  testing::ChainOptions o;
  o.keyframes = 40;
  o.links_back = 8;
  const testing::ImuChain chain = testing::makeImuChain(o);
  Isam2 isam;
  for (int i = 0; i < o.keyframes; ++i)
    ASSERT_TRUE(isam.update(chain.factors[i], chain.initial[i]).ok());
  const Values batch = batchOptimum(chain.allFactors(), chain.allInitial());
  const double diff = testing::maxDifference(isam.calculateEstimate(), batch);
  std::cout << "max |iSAM2 - batch| with default thresholds: " << diff << '\n';
  EXPECT_LT(diff, 0.02);
}

TEST(Isam2, PerTypeThresholdsDecideWhichVariablesAreRelinearised) {
  testing::ChainOptions o;
  o.keyframes = 15;
  o.links_back = 5;
  const testing::ImuChain chain = testing::makeImuChain(o);
  const double never = 1e9;
  Isam2Params p;
  p.relinearize_skip = 1;
  p.relinearize_thresholds['x'] = (VecX(6) << 1e-6, 1e-6, 1e-6, never, never, never).finished();
  p.relinearize_thresholds['v'] = VecX::Constant(3, never);
  p.relinearize_thresholds['b'] = VecX::Constant(6, never);
  Isam2 isam(p);
  int relinearised = 0;
  for (int i = 0; i < o.keyframes; ++i) {
    const Isam2Result r = isam.update(chain.factors[i], chain.initial[i]);
    ASSERT_TRUE(r.ok()) << r.message;
    for (Key k : r.relinearized_keys) {
      EXPECT_EQ(symbolChr(k), 'x') << keyToString(k);  // only poses, by their rotation
      ++relinearised;
    }
  }
  EXPECT_GT(relinearised, 0);
  // With every threshold out of reach nothing is relinearised.
  p.relinearize_thresholds['x'] = VecX::Constant(6, never);
  Isam2 none(p);
  for (int i = 0; i < o.keyframes; ++i) {
    EXPECT_EQ(none.update(chain.factors[i], chain.initial[i]).variables_relinearized, 0);
  }
}

// Variables the caller names are relinearised whatever the thresholds (here out of reach):
// exactly those with a non-zero Delta, their Delta moves into the linearisation point, and
// the estimate is the same as before to first order (Theta (+) Delta is unchanged by the move).
TEST(Isam2, NamedVariablesAreRelinearisedWhateverTheThresholds) {
  testing::ChainOptions o;
  o.keyframes = 10;
  o.links_back = 3;
  const testing::ImuChain chain = testing::makeImuChain(o);
  Isam2Params p;
  p.relinearize_skip = 1;
  p.relinearize_threshold = 1e9;  // never by threshold
  Isam2 isam(p);
  ASSERT_TRUE(feedChain(isam, chain));
  const Key newest = X(o.keyframes - 1), older = V(o.keyframes - 2);
  ASSERT_GT(isam.delta(newest).norm(), 1e-6);  // the initial values were off
  const Pose3 before = isam.estimate<Pose3>(newest);
  const double step = isam.delta(newest).norm();
  const Isam2Result r = isam.update({}, {}, {}, {newest, older, Key(123456789)});
  ASSERT_TRUE(r.ok()) << r.message;
  EXPECT_EQ(r.relinearized_keys,
            (std::vector<Key>{std::min(newest, older), std::max(newest, older)}));
  // The linearisation point took the step; the new Delta is the next Gauss-Newton step,
  // much smaller than the first.
  const Pose3 theta = isam.linearizationPoint().at<Pose3>(newest);
  EXPECT_LT((theta.translation() - before.translation()).norm(), 1e-12);
  EXPECT_LT(isam.delta(newest).norm(), 0.1 * step);
  // Nothing named: nothing relinearised.
  EXPECT_EQ(isam.update().variables_relinearized, 0);
}

TEST(Isam2, MarginalCovarianceEqualsTheInverseBatchInformation) {
  testing::ChainOptions o;
  o.keyframes = 6;
  o.links_back = 5;
  const testing::ImuChain chain = testing::makeImuChain(o);
  const Isam2Params p = testing::exactIsam2Params();
  Isam2 isam(p);
  for (int i = 0; i < o.keyframes; ++i)
    ASSERT_TRUE(isam.update(chain.factors[i], chain.initial[i]).ok());
  // Dense information J^T J at iSAM2's linearisation point.
  const Values& theta = isam.linearizationPoint();
  const testing::DenseSystem sys = testing::denseSystem(isam.factors(), theta);
  const auto& off = sys.offset;
  const MatX cov = sys.H.inverse();
  theta.forEachKey([&](Key k) {
    const MatX expected = cov.block(off.at(k), off.at(k), theta.dim(k), theta.dim(k));
    const MatX got = isam.marginalCovariance(k);
    EXPECT_LT((got - expected).norm(), 1e-8 * expected.norm()) << keyToString(k);
  });
}

TEST(Isam2, MarginalCovarianceStaysAccurateDeepInALongChain) {
  // 60 keyframes with links 8 back give a tree about 160 cliques deep: the marginals of the
  // oldest variables come through the whole path. Default (threshold) relinearisation, so
  // the tree is built by partial updates.
  testing::ChainOptions o;
  o.keyframes = 60;
  o.links_back = 8;
  o.pose_priors = false;
  const testing::ImuChain chain = testing::makeImuChain(o);
  Isam2 isam;
  ASSERT_TRUE(feedChain(isam, chain));
  EXPECT_GT(isam.cliqueDepth(V(2)), 100);
  const Values& theta = isam.linearizationPoint();
  const testing::DenseSystem sys = testing::denseSystem(isam.factors(), theta);
  const auto& off = sys.offset;
  const MatX cov = sys.H.ldlt().solve(MatX::Identity(sys.H.rows(), sys.H.cols()));
  double worst = 0.0;
  for (Key k : {V(2), X(2), B(2), V(30), X(59), V(59)}) {
    const MatX expected = cov.block(off.at(k), off.at(k), theta.dim(k), theta.dim(k));
    const MatX got = isam.marginalCovariance(k);
    worst = std::max(worst, (got - expected).norm() / expected.norm());
    EXPECT_GT(Eigen::SelfAdjointEigenSolver<MatX>(got).eigenvalues().minCoeff(), 0.0);
  }
  std::cout << "worst relative marginal error, depth " << isam.cliqueDepth(V(2)) << ": " << worst
            << '\n';
  EXPECT_LT(worst, 1e-8);
}

TEST(Isam2, JointMarginalCovarianceEqualsTheBlocksOfTheInverseInformation) {
  // Variables of the newest state (in the root) and old ones deep in the tree, in one call:
  // the joint block, cross-covariances included, against the dense inverse.
  testing::ChainOptions o;
  o.keyframes = 30;
  o.links_back = 5;
  o.pose_priors = false;
  const testing::ImuChain chain = testing::makeImuChain(o);
  Isam2 isam;
  ASSERT_TRUE(feedChain(isam, chain));
  const Values& theta = isam.linearizationPoint();
  const testing::DenseSystem sys = testing::denseSystem(isam.factors(), theta);
  const MatX cov = sys.H.ldlt().solve(MatX::Identity(sys.H.rows(), sys.H.cols()));
  for (const std::vector<Key>& keys : {std::vector<Key>{X(29), V(29), B(29)},
                                       std::vector<Key>{V(3), X(29), B(12)}}) {
    int n = 0;
    for (Key k : keys) n += static_cast<int>(theta.dim(k));
    MatX expected(n, n);
    int r = 0;
    for (Key a : keys) {
      int c = 0;
      for (Key b : keys) {
        expected.block(r, c, theta.dim(a), theta.dim(b)) =
            cov.block(sys.offset.at(a), sys.offset.at(b), theta.dim(a), theta.dim(b));
        c += static_cast<int>(theta.dim(b));
      }
      r += static_cast<int>(theta.dim(a));
    }
    const MatX got = isam.jointMarginalCovariance(keys);
    EXPECT_LT((got - expected).norm(), 1e-8 * expected.norm()) << keyToString(keys.front());
    // The cross-covariance of the first two variables is not negligible, so a
    // block-diagonal answer would fail.
    const int d0 = static_cast<int>(theta.dim(keys[0])), d1 = static_cast<int>(theta.dim(keys[1]));
    EXPECT_GT(expected.block(0, d0, d0, d1).norm(), 1e-3 * expected.norm());
  }
}

TEST(Isam2, AFailedUpdateAfterRelinearisationLeavesTheStateExactlyAsBefore) {
  testing::ChainOptions o;
  o.keyframes = 12;
  o.links_back = 8;
  const testing::ImuChain chain = testing::makeImuChain(o);
  Isam2Params p;
  p.relinearize_threshold = 0.0;  // the failing update relinearises every variable first
  p.relinearize_skip = 1;
  Isam2 a(p), b(p);
  for (int i = 0; i < 10; ++i) {
    ASSERT_TRUE(a.update(chain.factors[i], chain.initial[i]).ok());
    ASSERT_TRUE(b.update(chain.factors[i], chain.initial[i]).ok());
  }
  // On `a` only: a NaN factor on an old variable, after relinearisation has run.
  FactorGraph bad;
  bad.emplace<PriorFactor<Vec3>>(V(3), Vec3(std::nan(""), 0, 0), NoiseModel::isotropic(3, 1.0));
  const Isam2Result r = a.update(bad);
  EXPECT_EQ(r.status, Isam2Status::kNonFinite);
  EXPECT_EQ(r.variables_relinearized, 0);
  // Both continue identically.
  for (int i = 10; i < 12; ++i) {
    ASSERT_TRUE(a.update(chain.factors[i], chain.initial[i]).ok());
    ASSERT_TRUE(b.update(chain.factors[i], chain.initial[i]).ok());
  }
  EXPECT_LT(testing::maxDifference(a.calculateEstimate(), b.calculateEstimate()), 1e-12);
  EXPECT_LT(testing::maxDifference(a.linearizationPoint(), b.linearizationPoint()), 1e-12);
  EXPECT_EQ(a.factors().size(), b.factors().size());
}

TEST(Isam2, RemovingAFactorAndAddingItsReplacementEqualsBuildingWithoutIt) {
  testing::ChainOptions o;
  o.keyframes = 10;
  o.links_back = 8;
  const testing::ImuChain chain = testing::makeImuChain(o);
  const Isam2Params p = testing::exactIsam2Params();
  Isam2 isam(p);
  std::vector<std::size_t> prior_index(o.keyframes);
  for (int i = 0; i < o.keyframes; ++i) {
    const Isam2Result r = isam.update(chain.factors[i], chain.initial[i]);
    ASSERT_TRUE(r.ok());
    prior_index[i] = r.new_factor_indices.front();  // the pose prior comes first
  }
  // Replace the pose prior of keyframe 4 by one 0.5 m away (a structureless factor that
  // gains an observation is replaced the same way).
  const auto& old =
      dynamic_cast<const PriorFactor<Pose3>&>(*isam.factors().factors()[prior_index[4]]);
  FactorGraph replacement;
  replacement.emplace<PriorFactor<Pose3>>(
      X(4), Pose3(old.prior().rotation(), old.prior().translation() + Vec3(0.5, 0, 0)),
      old.noiseModel());
  const Isam2Result r = isam.update(replacement, Values(), {prior_index[4]});
  ASSERT_TRUE(r.ok()) << r.message;
  EXPECT_EQ(isam.factors().factors()[prior_index[4]], nullptr);
  iterate(isam, 20, 1e-10);

  FactorGraph expected_graph;
  const FactorGraph all = chain.allFactors();
  for (const auto& f : all.factors()) {
    if (f.get() != &old) expected_graph.add(f);
  }
  expected_graph.add(replacement.factors().front());
  const Values batch = batchOptimum(expected_graph, chain.allInitial());
  EXPECT_LT(testing::maxDifference(isam.calculateEstimate(), batch), 1e-6);
  EXPECT_GT(
      batch.at<Pose3>(X(4)).translation().x() -
          batchOptimum(chain.allFactors(), chain.allInitial()).at<Pose3>(X(4)).translation().x(),
      1e-3);  // the replacement did change the solution
}

TEST(Isam2, AGraphWithoutPriorGetsTheRankDeficientStatusAndChangesNothing) {
  testing::ChainOptions o;
  o.keyframes = 3;
  o.state_prior = false;
  o.pose_priors = false;
  const testing::ImuChain chain = testing::makeImuChain(o);
  Isam2 isam;
  // Keyframe 0 alone has no factor at all.
  Isam2Result r = isam.update(chain.factors[0], chain.initial[0]);
  EXPECT_EQ(r.status, Isam2Status::kRankDeficient);
  EXPECT_NE(r.message.find("not constrained"), std::string::npos) << r.message;
  EXPECT_EQ(isam.numVariables(), 0u);
  // Two keyframes joined by IMU and bias factors: position and yaw are still free.
  Values both = chain.initial[0];
  both.insertAll(chain.initial[1]);
  r = isam.update(chain.factors[1], both);
  EXPECT_EQ(r.status, Isam2Status::kRankDeficient) << r.message;
  EXPECT_NE(r.message.find("is not constrained"), std::string::npos) << r.message;
  EXPECT_EQ(isam.numVariables(), 0u);
  EXPECT_EQ(isam.factors().size(), 0u);
  // The solver is still usable: the same data with a prior goes through.
  testing::ChainOptions ok = o;
  ok.state_prior = true;
  const testing::ImuChain good = testing::makeImuChain(ok);
  r = isam.update(good.factors[0], good.initial[0]);
  EXPECT_TRUE(r.ok()) << r.message;
  EXPECT_TRUE(isam.calculateEstimate().at<Pose3>(X(0)).translation().allFinite());
}

TEST(Isam2, RejectsFactorsOnUnknownVariablesAndBadRemovals) {
  Isam2 isam;
  FactorGraph g;
  g.emplace<PriorFactor<Vec3>>(V(0), Vec3::Zero(), NoiseModel::isotropic(3, 1.0));
  Isam2Result r = isam.update(g, Values());
  EXPECT_EQ(r.status, Isam2Status::kInvalidInput);
  EXPECT_NE(r.message.find("v0"), std::string::npos);
  Values v;
  v.insert(V(0), Vec3(1, 2, 3));
  ASSERT_TRUE(isam.update(g, v).ok());
  r = isam.update(FactorGraph(), Values(), {7});
  EXPECT_EQ(r.status, Isam2Status::kInvalidInput);
  EXPECT_LT((isam.estimate<Vec3>(V(0))).norm(), 1e-12);
  EXPECT_LT((isam.marginalCovariance(V(0)) - Mat3::Identity()).norm(), 1e-12);
}

TEST(Isam2, ANonFiniteFactorIsReportedAndRolledBack) {
  Isam2 isam;
  FactorGraph g;
  g.emplace<PriorFactor<Vec3>>(V(0), Vec3::Zero(), NoiseModel::isotropic(3, 1.0));
  Values v;
  v.insert(V(0), Vec3(1, 2, 3));
  ASSERT_TRUE(isam.update(g, v).ok());
  FactorGraph bad;
  bad.emplace<PriorFactor<Vec3>>(V(0), Vec3(std::nan(""), 0, 0), NoiseModel::isotropic(3, 1.0));
  const Isam2Result r = isam.update(bad);
  EXPECT_EQ(r.status, Isam2Status::kNonFinite);
  EXPECT_EQ(isam.factors().size(), 1u);
  EXPECT_TRUE(isam.estimate<Vec3>(V(0)).allFinite());
}

}  // namespace
}  // namespace mvio
