#include <mvio/graph/factor_graph.h>

namespace mvio {

std::size_t FactorGraph::add(FactorPtr f) {
  MVIO_ASSERT(f != nullptr, "null factor");
  factors_.push_back(std::move(f));
  return factors_.size() - 1;
}

void FactorGraph::remove(std::size_t i) {
  MVIO_ASSERT(i < factors_.size() && factors_[i], "no factor at index {}", i);
  factors_[i].reset();
}

void FactorGraph::truncate(std::size_t n) {
  if (n < factors_.size()) factors_.resize(n);
}

double FactorGraph::error(const Values& x) const {
  double e = 0.0;
  for (const auto& f : factors_) {
    if (f) e += f->error(x);
  }
  return e;
}

}  // namespace mvio
