#pragma once
/// The manifold concept every optimisation variable satisfies, and its traits.
///
/// A type T is a manifold when it provides (directly or through a Manifold<T> specialisation)
///   kDim                          the tangent dimension, known at compile time;
///   retract(x, d) -> T            x (+) d, with retract(x, 0) = x;
///   local(x, y) -> tangent        y (-) x, with local(x, retract(x, d)) = d for small d
///                                 and local(x, x) = 0.
/// tests/geometry/test_manifold_laws.cc holds every manifold type of mvio to these laws.
#include <mvio/core/types.h>

namespace mvio {

/// Default: forwards to T::kDim, T::retract and T::local (SO3, Pose3, NavState, ImuBias).
template <class T>
struct Manifold {
  static constexpr int kDim = T::kDim;
  using Tangent = VecN<kDim>;
  static T retract(const T& x, const Tangent& d) { return x.retract(d); }
  static Tangent local(const T& x, const T& y) { return x.local(y); }
};

/// Fixed-size column vectors are vector spaces: retract is addition.
template <int N>
struct Manifold<Eigen::Matrix<double, N, 1>> {
  static_assert(N > 0, "dynamic-size vectors are not a manifold with a fixed dimension");
  static constexpr int kDim = N;
  using Tangent = VecN<N>;
  static VecN<N> retract(const VecN<N>& x, const Tangent& d) { return x + d; }
  static Tangent local(const VecN<N>& x, const VecN<N>& y) { return y - x; }
};

}  // namespace mvio

namespace mvio {

/// local(x, y) and, if J_y is non-null, its Jacobian with respect to the retraction of y:
/// J_y = d local(x, retract(y, d)) / d d at d = 0. Types provide it as local(y, J_y);
/// for vectors it is the identity.
template <class T>
VecN<Manifold<T>::kDim> localWithJacobian(const T& x, const T& y,
                                          MatRC<Manifold<T>::kDim, Manifold<T>::kDim>* J_y) {
  if constexpr (requires { x.local(y, J_y); }) {
    return x.local(y, J_y);
  } else {
    if (J_y) J_y->setIdentity();
    return Manifold<T>::local(x, y);
  }
}

}  // namespace mvio
