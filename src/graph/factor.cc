#include <mvio/graph/factor.h>

namespace mvio {

Factor::Factor(std::vector<Key> keys, NoiseModel noise)
    : keys_(std::move(keys)), noise_(std::move(noise)) {
  MVIO_ASSERT(!keys_.empty(), "a factor needs at least one variable");
}

VecX Factor::linearize(const Values& x, std::vector<MatX>* J) const {
  VecX r = unwhitenedError(x, J);
  noise_.whitenInPlace(r);
  if (J) {
    for (MatX& block : *J) noise_.whitenInPlace(block);
  }
  return r;
}

double Factor::error(const Values& x) const { return noise_.cost(unwhitenedError(x)); }

}  // namespace mvio
