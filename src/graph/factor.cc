#include <cmath>

#include <mvio/graph/factor.h>

namespace mvio {

Factor::Factor(std::vector<Key> keys, NoiseModel noise)
    : keys_(std::move(keys)), noise_(std::move(noise)) {
  MVIO_ASSERT(!keys_.empty(), "a factor needs at least one variable");
}

void Factor::setRobustLoss(const RobustLoss& loss) {
  MVIO_ASSERT(loss.type == RobustLoss::Type::kNone || (std::isfinite(loss.k) && loss.k > 0.0),
              "robust loss threshold must be positive, got {}", loss.k);
  loss_ = loss;
}

VecX Factor::linearize(const Values& x, std::vector<MatX>* J) const {
  VecX r = unwhitenedError(x, J);
  noise_.whitenInPlace(r);
  if (J) {
    for (MatX& block : *J) noise_.whitenInPlace(block);
  }
  if (loss_.type != RobustLoss::Type::kNone) {
    const double s = std::sqrt(loss_.weight(r.norm()));
    r *= s;
    if (J) {
      for (MatX& block : *J) block *= s;
    }
  }
  return r;
}

bool Factor::linearizeFinite(const Values& x, VecX* r, std::vector<MatX>* J) const {
  *r = linearize(x, J);
  bool finite = r->allFinite();
  if (J) {
    for (const MatX& b : *J) finite = finite && b.allFinite();
  }
  return finite;
}

bool Factor::linearizeHessian(const Values& x, MatX* H, VecX* g) const {
  std::vector<MatX> J;
  VecX r;
  if (!linearizeFinite(x, &r, &J)) return false;
  Eigen::Index n = 0;
  for (const MatX& b : J) n += b.cols();
  MatX A(r.size(), n);
  Eigen::Index c = 0;
  for (const MatX& b : J) {
    A.middleCols(c, b.cols()) = b;
    c += b.cols();
  }
  H->noalias() = A.transpose() * A;
  g->noalias() = -(A.transpose() * r);
  return true;
}

std::string Factor::keysToString() const {
  std::string out;
  for (Key k : keys_) out += (out.empty() ? "" : ", ") + keyToString(k);
  return "(" + out + ")";
}

double Factor::error(const Values& x) const {
  VecX r = unwhitenedError(x);
  noise_.whitenInPlace(r);
  return loss_.cost(r.norm());
}

}  // namespace mvio
