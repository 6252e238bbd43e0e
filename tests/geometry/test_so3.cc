// SO(3): Exp/Log round trips, right Jacobians against central differences, and the nasty
// fixtures of a Lie group suite (zero, 1e-12, 1e-8, within 1e-6 of pi, exactly pi).
#include <cmath>
#include <vector>

#include <gtest/gtest.h>

#include <mvio/core/assert.h>
#include <mvio/geometry/so3.h>

#include "testing/numerical.h"

namespace mvio {
namespace {

using testing::jacobianNear;
using testing::numericalJacobian;

// Tangent vectors of every regime, with the step a central difference can take there
// without crossing the cut at |phi| = pi.
struct Fixture {
  Vec3 phi;
  double h;
};

std::vector<Fixture> fixtures() {
  std::vector<Fixture> f;
  const Vec3 axis = Vec3(0.3, -0.5, 0.8).normalized();
  f.push_back({Vec3::Zero(), 1e-5});
  f.push_back({1e-12 * axis, 1e-5});
  f.push_back({1e-8 * axis, 1e-5});
  f.push_back({1e-4 * axis, 1e-5});
  f.push_back({1e-2 * axis, 1e-5});  // the series / closed-form switch
  f.push_back({(1e-2 + 1e-12) * axis, 1e-5});
  f.push_back({(M_PI - 1e-6) * axis, 2e-7});
  f.push_back({(M_PI - 1e-6) * Vec3::UnitX(), 2e-7});
  testing::Random rng(7);
  for (int i = 0; i < 100; ++i)
    f.push_back({rng.uniform(0.0, M_PI - 1e-3) * rng.unitVector(), 1e-6});
  return f;
}

TEST(SO3, HatIsTheCrossProductAndVeeItsInverse) {
  testing::Random rng(1);
  for (int i = 0; i < 20; ++i) {
    const Vec3 a = rng.normal3(), b = rng.normal3();
    EXPECT_LT((hat(a) * b - a.cross(b)).norm(), 1e-15);
    EXPECT_LT((vee(hat(a)) - a).norm(), 1e-15);
    EXPECT_LT((hat(a) + hat(a).transpose()).norm(), 1e-15);
  }
}

TEST(SO3, ExpIsARotationAndMatchesAngleAxis) {
  for (const auto& [phi, h] : fixtures()) {
    const Mat3 R = expMap(phi);
    EXPECT_LT((R.transpose() * R - Mat3::Identity()).norm(), 1e-14) << phi.transpose();
    EXPECT_NEAR(R.determinant(), 1.0, 1e-14);
    const double t = phi.norm();
    const Mat3 ref = t > 0 ? Eigen::AngleAxisd(t, phi / t).toRotationMatrix() : Mat3::Identity();
    EXPECT_LT((R - ref).norm(), 1e-14) << phi.transpose();
  }
}

TEST(SO3, LogOfExpIsIdentityBelowPi) {
  for (const auto& [phi, h] : fixtures()) {
    const Vec3 back = logMap(expMap(phi));
    // Shepperd's method keeps full precision up to pi (measured 5e-16 at pi - 1e-6); an
    // acos-based Log would lose ~eps / sin(theta) there and fail this.
    const double tol = 1e-14 * std::max(1.0, phi.norm());
    EXPECT_LT((back - phi).norm(), tol) << "phi = " << phi.transpose();
  }
}

TEST(SO3, ExpOfLogIsIdentity) {
  testing::Random rng(3);
  for (int i = 0; i < 200; ++i) {
    const Mat3 R = rng.rotation().matrix();
    EXPECT_LT((expMap(logMap(R)) - R).norm(), 1e-13);
  }
}

TEST(SO3, LogAtExactlyPiHasAngleOfPiAndTheRightAxis) {
  for (const Vec3& axis :
       std::vector<Vec3>{Vec3::UnitX(), Vec3::UnitY(), Vec3::UnitZ(),
                         Vec3(1.0, 1.0, 1.0).normalized(), Vec3(-0.2, 0.7, 0.3).normalized()}) {
    const Mat3 R = Eigen::AngleAxisd(M_PI, axis).toRotationMatrix();
    const Vec3 phi = logMap(R);
    ASSERT_TRUE(phi.allFinite());
    EXPECT_NEAR(phi.norm(), M_PI, 1e-12);
    EXPECT_NEAR(std::abs(phi.normalized().dot(axis)), 1.0, 1e-12);  // +-axis are both valid
    EXPECT_LT((expMap(phi) - R).norm(), 1e-12);
  }
}

TEST(SO3, LogJustPastPiWrapsToTheShortRotation) {
  const Vec3 axis = Vec3(0.6, 0.0, 0.8);
  const Vec3 phi = logMap(expMap((M_PI + 1e-3) * axis));
  EXPECT_NEAR(phi.norm(), M_PI - 1e-3, 1e-12);
  EXPECT_NEAR(phi.normalized().dot(-axis), 1.0, 1e-12);
}

TEST(SO3, RightJacobianMatchesCentralDifferences) {
  // Exp(phi + d) = Exp(phi) Exp(Jr(phi) d): Jr = d/dd Log(Exp(phi)^T Exp(phi + d)).
  for (const auto& [phi, h] : fixtures()) {
    const Mat3 R0t = expMap(phi).transpose();
    const auto f = [&](const Vec3& p) -> VecX { return logMap(R0t * expMap(p)); };
    EXPECT_TRUE(jacobianNear(rightJacobian(phi), numericalJacobian(f, phi, h)))
        << "phi = " << phi.transpose();
  }
}

TEST(SO3, RightJacobianInverseMatchesCentralDifferences) {
  // Log(Exp(phi) Exp(d)) = phi + Jr^-1(phi) d.
  for (const auto& [phi, h] : fixtures()) {
    const Mat3 R0 = expMap(phi);
    const auto f = [&](const Vec3& d) -> VecX { return logMap(R0 * expMap(d)); };
    const MatX num = numericalJacobian(f, Vec3(Vec3::Zero()), h);
    // Near pi the difference quotient loses digits to rounding (step 2e-7): 1e-6 still holds.
    EXPECT_TRUE(jacobianNear(rightJacobianInverse(phi), num)) << "phi = " << phi.transpose();
  }
}

TEST(SO3, RightJacobianInverseTimesRightJacobianIsIdentity) {
  for (const auto& [phi, h] : fixtures()) {
    EXPECT_LT((rightJacobianInverse(phi) * rightJacobian(phi) - Mat3::Identity()).norm(), 1e-12)
        << phi.transpose();
  }
}

TEST(SO3, ExpAndRightJacobianTogetherEqualSeparateCalls) {
  for (const auto& [phi, h] : fixtures()) {
    Mat3 R, J;
    expMapAndRightJacobian(phi, &R, &J);
    EXPECT_EQ(R, expMap(phi));
    EXPECT_EQ(J, rightJacobian(phi));
  }
}

TEST(SO3, SeriesBranchMatchesExtendedPrecisionClosedForms) {
  // Just below the switch to the series (|phi| < 1e-2) the closed forms, evaluated in long
  // double (64-bit mantissa), are accurate to ~1e-18: the series must agree to rounding.
  using LD = long double;
  const Vec3 axis = Vec3(1.0, 2.0, -0.5).normalized();
  for (double t : {1e-2 * (1 - 1e-12), 5e-3, 1e-3}) {
    const Vec3 phi = t * axis;
    const Eigen::Matrix<LD, 3, 1> p = phi.cast<LD>();
    Eigen::Matrix<LD, 3, 3> H;
    H << 0, -p.z(), p.y(), p.z(), 0, -p.x(), -p.y(), p.x(), 0;
    const LD tl = t;
    const Eigen::Matrix<LD, 3, 3> I = Eigen::Matrix<LD, 3, 3>::Identity();
    const Eigen::Matrix<LD, 3, 3> R =
        I + (std::sin(tl) / tl) * H + ((1 - std::cos(tl)) / (tl * tl)) * H * H;
    const Eigen::Matrix<LD, 3, 3> Jr =
        I - ((1 - std::cos(tl)) / (tl * tl)) * H + ((tl - std::sin(tl)) / (tl * tl * tl)) * H * H;
    const Eigen::Matrix<LD, 3, 3> Jinv =
        I + 0.5L * H + (1 / (tl * tl) - (1 + std::cos(tl)) / (2 * tl * std::sin(tl))) * H * H;
    EXPECT_LT((expMap(phi) - R.cast<double>()).norm(), 4e-16) << t;
    EXPECT_LT((rightJacobian(phi) - Jr.cast<double>()).norm(), 4e-16) << t;
    EXPECT_LT((rightJacobianInverse(phi) - Jinv.cast<double>()).norm(), 4e-16) << t;
  }
}

TEST(SO3, GroupOperationsAgreeWithMatrices) {
  testing::Random rng(5);
  for (int i = 0; i < 50; ++i) {
    const SO3 a = rng.rotation(), b = rng.rotation();
    const Vec3 x = rng.normal3();
    EXPECT_LT(((a * b).matrix() - a.matrix() * b.matrix()).norm(), 1e-15);
    EXPECT_LT(((a * b) * x - a * (b * x)).norm(), 1e-13);
    EXPECT_LT(((a * a.inverse()).matrix() - Mat3::Identity()).norm(), 1e-14);
    EXPECT_LT((SO3::fromQuaternion(a.quaternion()).matrix() - a.matrix()).norm(), 1e-14);
  }
}

TEST(SO3, NormalizedRestoresOrthonormalityAfterLongProducts) {
  testing::Random rng(11);
  SO3 R;
  for (int i = 0; i < 100000; ++i) R = R * SO3::exp(rng.normal3(0.1));
  const Mat3 drifted = R.matrix();
  const Mat3 fixed = R.normalized().matrix();
  EXPECT_LT((fixed.transpose() * fixed - Mat3::Identity()).norm(), 1e-15);
  EXPECT_LT((fixed - drifted).norm(), 1e-9);  // nearby: only the drift is removed
}

TEST(SO3, FromMatrixRejectsNonRotations) {
  Mat3 M = Mat3::Identity();
  M(0, 0) = 1.1;
  EXPECT_THROW(SO3::fromMatrix(M), InvariantError);
  EXPECT_THROW(SO3::fromMatrix(-Mat3::Identity()), InvariantError);  // det = -1
  Mat3 nan = Mat3::Identity();
  nan(1, 2) = std::nan("");
  EXPECT_THROW(SO3::fromMatrix(nan), InvariantError);
  EXPECT_THROW(SO3::fromQuaternion(Eigen::Quaterniond(0, 0, 0, 0)), InvariantError);
}

TEST(SO3, ProjectedGivesTheNearestRotation) {
  testing::Random rng(13);
  const Mat3 R = rng.rotation().matrix();
  Mat3 noisy = R;
  noisy += 1e-3 * Mat3::Random();
  const Mat3 P = SO3::projected(noisy).matrix();
  EXPECT_LT((P.transpose() * P - Mat3::Identity()).norm(), 1e-14);
  EXPECT_GT(P.determinant(), 0.0);
  // Nearest in Frobenius: no small rotation of P is closer to the noisy matrix.
  for (int i = 0; i < 50; ++i) {
    const Mat3 Q = P * expMap(rng.normal3(1e-4));
    EXPECT_LE((P - noisy).norm(), (Q - noisy).norm() + 1e-15);
  }
  // A reflection is projected onto a rotation, not kept.
  EXPECT_GT(SO3::projected(-Mat3::Identity()).matrix().determinant(), 0.0);
}

}  // namespace
}  // namespace mvio
