#pragma once
/// Central-difference Jacobians taken through the same retraction the solver uses, and a
/// comparison that reports where an analytic Jacobian departs from them.
#include <random>

#include <gtest/gtest.h>

#include <mvio/core/manifold.h>
#include <mvio/core/random.h>
#include <mvio/core/types.h>
#include <mvio/geometry/so3.h>

namespace mvio::testing {

/// d f(retract(x, d)) / d d at d = 0, by central differences with step h.
/// f returns any Eigen vector; the result has f's rows and X's tangent dimension.
template <class X, class F>
MatX numericalJacobian(F&& f, const X& x, double h = 1e-5) {
  constexpr int n = Manifold<X>::kDim;
  const VecX f0 = f(x);
  MatX J(f0.size(), n);
  for (int i = 0; i < n; ++i) {
    VecN<n> d = VecN<n>::Zero();
    d[i] = h;
    const VecX fp = f(Manifold<X>::retract(x, d));
    const VecX fm = f(Manifold<X>::retract(x, -d));
    J.col(i) = (fp - fm) / (2.0 * h);
  }
  return J;
}

/// Block by block (3x3 blocks when both sizes are multiples of 3, else the whole matrix):
/// ||A_b - N_b||_F <= rel * max(||N_b||_F, floor). Each block is held to its own scale, so a
/// large block (a translation lever arm) cannot hide an error in a small one; the floor
/// makes the check absolute (rel * floor) for blocks that are zero or tiny.
inline ::testing::AssertionResult jacobianNear(const MatX& analytic, const MatX& numeric,
                                               double rel = 1e-6, double floor = 1e-2) {
  if (analytic.rows() != numeric.rows() || analytic.cols() != numeric.cols()) {
    return ::testing::AssertionFailure() << "size " << analytic.rows() << "x" << analytic.cols()
                                         << " vs " << numeric.rows() << "x" << numeric.cols();
  }
  if (!analytic.allFinite()) return ::testing::AssertionFailure() << "non-finite Jacobian";
  const bool blocks = analytic.rows() % 3 == 0 && analytic.cols() % 3 == 0;
  const Eigen::Index br = blocks ? 3 : analytic.rows(), bc = blocks ? 3 : analytic.cols();
  for (Eigen::Index r = 0; r < analytic.rows(); r += br) {
    for (Eigen::Index c = 0; c < analytic.cols(); c += bc) {
      const MatX a = analytic.block(r, c, br, bc), n = numeric.block(r, c, br, bc);
      const double err = (a - n).norm();
      const double tol = rel * std::max(n.norm(), floor);
      if (err > tol) {
        return ::testing::AssertionFailure()
               << "block at (" << r << ", " << c << "): |A - N| = " << err << " > " << tol
               << "\nanalytic:\n"
               << analytic << "\nnumeric:\n"
               << numeric;
      }
    }
  }
  return ::testing::AssertionSuccess();
}

/// A seeded generator for random fixtures.
class Random {
 public:
  explicit Random(std::uint64_t seed) : rng_(seed) {}
  double uniform(double lo, double hi) {
    return std::uniform_real_distribution<double>(lo, hi)(rng_);
  }
  double normal() { return n01_(rng_); }
  /// In a fixed order (normal3ZYX): the same draws with every compiler.
  Vec3 normal3(double sigma = 1.0) { return sigma * normal3ZYX(rng_, n01_); }
  Vec3 unitVector() { return normal3().normalized(); }
  /// A rotation of angle in [lo, hi] about a random axis.
  SO3 rotation(double lo = 0.0, double hi = M_PI) {
    return SO3::exp(uniform(lo, hi) * unitVector());
  }
  std::mt19937_64& engine() { return rng_; }

 private:
  std::mt19937_64 rng_;
  std::normal_distribution<double> n01_{0.0, 1.0};
};

}  // namespace mvio::testing
