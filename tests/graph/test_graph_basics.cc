// Keys, typed values on manifolds and noise models: the pieces of the factor interface.
#include <gtest/gtest.h>

#include <mvio/core/assert.h>
#include <mvio/geometry/pose3.h>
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

}  // namespace
}  // namespace mvio
