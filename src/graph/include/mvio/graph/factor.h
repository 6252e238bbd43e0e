#pragma once
/// The nonlinear factor interface the graph and solvers use.
///
/// A factor f(x_1..x_n) contributes 0.5 ||W r(x)||^2 to the cost, with r its unwhitened
/// residual and W the square-root information of its NoiseModel. Solvers call linearize(),
/// which returns the whitened residual W r and the whitened Jacobian blocks W dr/d(delta_k),
/// one per key, taken with respect to the variable's retraction (x_k <- retract(x_k, d)).
/// Whitening happens here and nowhere else.
#include <string>
#include <tuple>
#include <utility>
#include <vector>

#include <mvio/core/manifold.h>
#include <mvio/core/types.h>
#include <mvio/graph/key.h>
#include <mvio/graph/noise_model.h>
#include <mvio/graph/robust_loss.h>
#include <mvio/graph/values.h>

namespace mvio {

class Factor {
 public:
  Factor(std::vector<Key> keys, NoiseModel noise);
  virtual ~Factor() = default;
  Factor(const Factor&) = default;
  Factor& operator=(const Factor&) = default;

  const std::vector<Key>& keys() const { return keys_; }
  const NoiseModel& noiseModel() const { return noise_; }
  int residualDim() const { return noise_.dim(); }
  /// An optional robust loss (default none). Set it before the factor is shared.
  void setRobustLoss(const RobustLoss& loss);
  const RobustLoss& robustLoss() const { return loss_; }

  /// Unwhitened residual r(x); when J is non-null, one block dr/d(delta_k) per key
  /// (residualDim x dim(key)), resized by the callee.
  virtual VecX unwhitenedError(const Values& x, std::vector<MatX>* J = nullptr) const = 0;

  /// Whitened residual W r and whitened Jacobian blocks W J_k, both scaled by
  /// sqrt(w(||W r||)) when a robust loss is set.
  VecX linearize(const Values& x, std::vector<MatX>* J = nullptr) const;
  /// rho(||W r(x)||): 0.5 ||W r(x)||^2 without a robust loss.
  double error(const Values& x) const;
  /// The Gauss-Newton information form of the whitened linearisation over the factor's
  /// variables (in key order): H = A^T A and g = -A^T r with A = [W J_1 ... W J_n], r = W r
  /// (robust weights included). The default builds it from linearize(); factors with a
  /// cheaper closed form (the structureless vision factor's Schur complement) override it.
  /// Returns false if anything is not finite.
  virtual bool linearizeHessian(const Values& x, MatX* H, VecX* g) const;

  /// linearize() that returns false when the residual or a Jacobian is not finite.
  bool linearizeFinite(const Values& x, VecX* r, std::vector<MatX>* J) const;
  /// "(x1, v1, b1)": the factor's variables, for messages.
  std::string keysToString() const;

 private:
  std::vector<Key> keys_;
  NoiseModel noise_;
  RobustLoss loss_;
};

/// A factor with a fixed residual size and typed variables. Derived implements
///   VecN<R> evaluate(const Vars&... x, MatRC<R, Manifold<Vars>::kDim>*... J) const;
/// with null Jacobian pointers meaning "not needed".
template <class Derived, int R, class... Vars>
class TypedFactor : public Factor {
 public:
  static constexpr int kResidualDim = R;
  using Residual = VecN<R>;
  template <class V>
  using Jacobian = MatRC<R, Manifold<V>::kDim>;

  TypedFactor(std::vector<Key> keys, NoiseModel noise) : Factor(std::move(keys), std::move(noise)) {
    MVIO_ASSERT(this->keys().size() == sizeof...(Vars), "factor with {} keys for {} variables",
                this->keys().size(), sizeof...(Vars));
    MVIO_ASSERT(residualDim() == R, "noise model of dim {} for a residual of dim {}", residualDim(),
                R);
  }

  VecX unwhitenedError(const Values& x, std::vector<MatX>* J = nullptr) const final {
    return evaluateAt(x, J, std::index_sequence_for<Vars...>{});
  }

 private:
  template <std::size_t... I>
  VecX evaluateAt(const Values& x, std::vector<MatX>* J, std::index_sequence<I...>) const {
    const auto& self = static_cast<const Derived&>(*this);
    if (!J)
      return self.evaluate(x.at<Vars>(keys()[I])..., static_cast<Jacobian<Vars>*>(nullptr)...);
    std::tuple<Jacobian<Vars>...> blocks;
    const VecX r = self.evaluate(x.at<Vars>(keys()[I])..., &std::get<I>(blocks)...);
    J->resize(sizeof...(Vars));
    (((*J)[I] = std::get<I>(blocks)), ...);
    return r;
  }
};

}  // namespace mvio
