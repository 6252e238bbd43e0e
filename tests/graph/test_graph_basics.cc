// Keys, typed values on manifolds and noise models: the pieces of the factor interface.
#include <gtest/gtest.h>

#include <mvio/core/assert.h>
#include <mvio/factors/imu_factor.h>
#include <mvio/geometry/pose3.h>
#include <mvio/graph/batch_solver.h>
#include <mvio/graph/factor.h>

#include "testing/numerical.h"

namespace mvio {
namespace {

TEST(Key, SymbolsRoundTripAndPrint) {
  const Key k = symbol('x', 12345);
  EXPECT_EQ(symbolChr(k), 'x');
  EXPECT_EQ(symbolIndex(k), 12345u);
  EXPECT_EQ(keyToString(k), "x12345");
  EXPECT_NE(symbol('x', 1), symbol('v', 1));
}

TEST(Values, TypedAccessRetractAndLocal) {
  Values x;
  const Pose3 T(SO3::exp(Vec3(0.1, 0.2, 0.3)), Vec3(1, 2, 3));
  x.insert(symbol('x', 0), T);
  x.insert(symbol('v', 0), Vec3(1, 0, 0));
  EXPECT_EQ(x.size(), 2u);
  EXPECT_EQ(x.dim(symbol('x', 0)), 6);
  EXPECT_EQ(x.dim(symbol('v', 0)), 3);
  EXPECT_THROW(x.insert(symbol('x', 0), T), InvariantError);
  EXPECT_THROW(x.at<Vec3>(symbol('x', 0)), InvariantError);   // wrong type
  EXPECT_THROW(x.at<Pose3>(symbol('x', 9)), InvariantError);  // missing

  Values y = x;  // deep copy
  const Vec6 d = (Vec6() << 0.01, -0.02, 0.03, 0.1, 0.2, 0.3).finished();
  y.retractInPlace(symbol('x', 0), d);
  y.retractInPlace(symbol('v', 0), Vec3(0, 1, 0));
  EXPECT_LT((x.localCoordinates(symbol('x', 0), y) - d).norm(), 1e-14);
  EXPECT_LT((y.at<Vec3>(symbol('v', 0)) - Vec3(1, 1, 0)).norm(), 1e-15);
  EXPECT_LT((x.at<Vec3>(symbol('v', 0)) - Vec3(1, 0, 0)).norm(), 1e-15);  // x unchanged
  EXPECT_THROW(y.retractInPlace(symbol('v', 0), VecX::Zero(4)), InvariantError);
}

TEST(NoiseModel, SqrtInformationOfAFullCovarianceIsUpperTriangular) {
  testing::Random rng(1);
  MatX L = MatX::Random(7, 7);
  const MatX cov = L * L.transpose() + 0.01 * MatX::Identity(7, 7);
  const NoiseModel n = NoiseModel::fromCovariance(cov);
  const MatX& W = n.sqrtInformation();
  EXPECT_TRUE(W.isUpperTriangular(0.0));
  EXPECT_LT((W.transpose() * W * cov - MatX::Identity(7, 7)).norm(), 1e-9);
  EXPECT_LT((n.covariance() - cov).norm(), 1e-9 * cov.norm());
  VecX r = VecX::Random(7);
  const double expected = 0.5 * r.dot(cov.ldlt().solve(r));
  EXPECT_NEAR(n.cost(r), expected, 1e-9 * expected);
  EXPECT_THROW(NoiseModel::fromCovariance(-cov), InvariantError);
  MatX asym = cov;
  asym(0, 1) += 0.5;
  EXPECT_THROW(NoiseModel::fromCovariance(asym), InvariantError);
}

TEST(NoiseModel, DiagonalAndIsotropic) {
  const NoiseModel d = NoiseModel::diagonal((VecX(3) << 0.1, 0.2, 0.5).finished());
  EXPECT_TRUE(d.isDiagonal());
  VecX r = VecX::Ones(3);
  d.whitenInPlace(r);
  EXPECT_LT((r - VecX((VecX(3) << 10.0, 5.0, 2.0).finished())).norm(), 1e-12);
  MatX J = MatX::Ones(3, 2);
  d.whitenInPlace(J);
  EXPECT_DOUBLE_EQ(J(2, 1), 2.0);
  EXPECT_THROW(NoiseModel::isotropic(3, 0.0), InvariantError);
  EXPECT_THROW(NoiseModel::diagonal((VecX(2) << 1.0, std::nan("")).finished()), InvariantError);
}

TEST(RobustLoss, WeightIsTheDerivativeOfTheCostOverE) {
  for (const RobustLoss& loss :
       {RobustLoss::none(), RobustLoss::huber(1.345), RobustLoss::cauchy(2.0)}) {
    for (double e : {0.1, 0.9, 1.3, 2.5, 10.0, 100.0}) {
      const double h = 1e-6;
      const double d = (loss.cost(e + h) - loss.cost(e - h)) / (2 * h);
      EXPECT_NEAR(loss.weight(e), d / e, 1e-7) << static_cast<int>(loss.type) << " at " << e;
    }
    EXPECT_NEAR(loss.cost(1e-3), 0.5e-6, 1e-12);  // quadratic near zero
  }
}

TEST(RobustLoss, DownweightsAnOutlierInASolve) {
  // Five measurements of a 3-vector, one of them 10 sigma off.
  const auto solve = [](const RobustLoss& loss) {
    FactorGraph g;
    const std::vector<Vec3> z{
        {1.0, 2.0, 3.0}, {1.1, 1.9, 3.0}, {0.9, 2.1, 3.1}, {1.0, 2.0, 2.9}, {11.0, 2.0, 3.0}};
    for (const Vec3& m : z) {
      auto f =
          std::make_shared<PriorFactor<Vec3>>(symbol('v', 0), m, NoiseModel::isotropic(3, 1.0));
      f->setRobustLoss(loss);
      g.add(f);
    }
    Values x;
    x.insert(symbol('v', 0), Vec3(1.0, 2.0, 3.0));
    const BatchSummary s = optimize(g, x);
    EXPECT_TRUE(s.usable()) << s.report();
    return x.at<Vec3>(symbol('v', 0));
  };
  const Vec3 plain = solve(RobustLoss::none());
  const Vec3 huber = solve(RobustLoss::huber(1.345));
  const Vec3 cauchy = solve(RobustLoss::cauchy(1.0));
  EXPECT_NEAR(plain.x(), 3.0, 1e-6);  // the mean, pulled 2 m by the outlier
  EXPECT_LT(std::abs(huber.x() - 1.0), 0.45);
  EXPECT_LT(std::abs(cauchy.x() - 1.0), 0.1);
}

}  // namespace
}  // namespace mvio
