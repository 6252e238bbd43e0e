#include <cmath>

#include <mvio/graph/robust_loss.h>

namespace mvio {

double RobustLoss::cost(double e) const {
  switch (type) {
    case Type::kNone:
      return 0.5 * e * e;
    case Type::kHuber:
      return e <= k ? 0.5 * e * e : k * (e - 0.5 * k);
    case Type::kCauchy:
      return 0.5 * k * k * std::log1p(e * e / (k * k));
  }
  return 0.5 * e * e;
}

double RobustLoss::weight(double e) const {
  switch (type) {
    case Type::kNone:
      return 1.0;
    case Type::kHuber:
      return e <= k ? 1.0 : k / e;
    case Type::kCauchy:
      return 1.0 / (1.0 + e * e / (k * k));
  }
  return 1.0;
}

}  // namespace mvio
