#pragma once
/// A set of nonlinear factors. Factors are shared and immutable once added; indices are
/// stable (a removed factor leaves an empty slot, never a shifted index).
#include <memory>
#include <vector>

#include <mvio/graph/factor.h>

namespace mvio {

class FactorGraph {
 public:
  using FactorPtr = std::shared_ptr<const Factor>;

  /// Adds a factor and returns its index.
  std::size_t add(FactorPtr f);
  template <class F, class... Args>
  std::size_t emplace(Args&&... args) {
    return add(std::make_shared<const F>(std::forward<Args>(args)...));
  }
  /// Empties slot i (its index is not reused).
  void remove(std::size_t i);
  /// Drops the slots from n on (to undo additions).
  void truncate(std::size_t n);

  /// Slots, including empty ones (nullptr).
  const std::vector<FactorPtr>& factors() const { return factors_; }
  std::size_t size() const { return factors_.size(); }

  /// Sum of 0.5 ||W r||^2 over the factors.
  double error(const Values& x) const;

 private:
  std::vector<FactorPtr> factors_;
};

}  // namespace mvio
