// Every manifold type of mvio obeys the laws stated in core/manifold.h, and the Jacobian of
// local() with respect to its second argument matches central differences.
#include <gtest/gtest.h>

#include <mvio/core/manifold.h>
#include <mvio/geometry/nav_state.h>
#include <mvio/imu/imu_types.h>

#include "testing/numerical.h"

namespace mvio {
namespace {

template <class T>
T randomElement(testing::Random& rng);
template <>
SO3 randomElement<SO3>(testing::Random& rng) {
  return rng.rotation(0.0, 3.1);
}
template <>
Pose3 randomElement<Pose3>(testing::Random& rng) {
  return Pose3(rng.rotation(0.0, 3.1), rng.normal3(5.0));
}
template <>
NavState randomElement<NavState>(testing::Random& rng) {
  return NavState(rng.rotation(0.0, 3.1), rng.normal3(5.0), rng.normal3(2.0));
}
template <>
ImuBias randomElement<ImuBias>(testing::Random& rng) {
  return ImuBias(rng.normal3(0.01), rng.normal3(0.1));
}
template <>
Vec3 randomElement<Vec3>(testing::Random& rng) {
  return rng.normal3(3.0);
}

template <class T>
VecN<Manifold<T>::kDim> randomTangent(testing::Random& rng, double scale) {
  VecN<Manifold<T>::kDim> d;
  for (int i = 0; i < d.size(); ++i) d[i] = scale * rng.normal();
  return d;
}

template <class T>
class ManifoldLaws : public ::testing::Test {};
using ManifoldTypes = ::testing::Types<SO3, Pose3, NavState, ImuBias, Vec3>;
TYPED_TEST_SUITE(ManifoldLaws, ManifoldTypes);

TYPED_TEST(ManifoldLaws, RetractOfZeroIsIdentity) {
  using M = Manifold<TypeParam>;
  testing::Random rng(1);
  for (int i = 0; i < 50; ++i) {
    const TypeParam x = randomElement<TypeParam>(rng);
    const TypeParam y = M::retract(x, M::Tangent::Zero());
    EXPECT_LT(M::local(x, y).norm(), 1e-12);
    EXPECT_LT(M::local(x, x).norm(), 1e-12);
  }
}

TYPED_TEST(ManifoldLaws, LocalInvertsRetract) {
  using M = Manifold<TypeParam>;
  testing::Random rng(2);
  for (double scale : {1e-9, 1e-4, 0.1, 0.5}) {
    for (int i = 0; i < 50; ++i) {
      const TypeParam x = randomElement<TypeParam>(rng);
      const auto d = randomTangent<TypeParam>(rng, scale);
      EXPECT_LT((M::local(x, M::retract(x, d)) - d).norm(), 1e-12 * std::max(1.0, 10 * d.norm()))
          << "scale " << scale;
    }
  }
}

TYPED_TEST(ManifoldLaws, LocalJacobianMatchesCentralDifferences) {
  testing::Random rng(3);
  for (int i = 0; i < 100; ++i) {
    const TypeParam x = randomElement<TypeParam>(rng);
    const TypeParam y = Manifold<TypeParam>::retract(x, randomTangent<TypeParam>(rng, 0.5));
    constexpr int n = Manifold<TypeParam>::kDim;
    MatRC<n, n> J;
    localWithJacobian(x, y, &J);
    const auto f = [&](const TypeParam& yy) -> VecX {
      return localWithJacobian<TypeParam>(x, yy, nullptr);
    };
    EXPECT_TRUE(testing::jacobianNear(J, testing::numericalJacobian(f, y)));
  }
}

}  // namespace
}  // namespace mvio
