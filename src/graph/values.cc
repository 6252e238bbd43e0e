#include <mvio/graph/values.h>

namespace mvio {

Values::Values(const Values& other) {
  for (const auto& [k, v] : other.map_) map_.emplace(k, v->clone());
}

Values& Values::operator=(const Values& other) {
  if (this != &other) {
    Values copy(other);
    *this = std::move(copy);
  }
  return *this;
}

void Values::erase(Key key) {
  MVIO_ASSERT(map_.erase(key) == 1, "no variable {} to erase", keyToString(key));
}

void Values::copyEntry(Key key, const Values& from) { map_[key] = from.entry(key).clone(); }

void Values::insertAll(const Values& other) {
  for (const auto& [k, v] : other.map_) {
    const bool inserted = map_.emplace(k, v->clone()).second;
    MVIO_ASSERT(inserted, "variable {} already exists", keyToString(k));
  }
}

const Values::Concept& Values::entry(Key key) const {
  auto it = map_.find(key);
  MVIO_ASSERT(it != map_.end(), "no variable {}", keyToString(key));
  return *it->second;
}

void Values::retractInPlace(Key key, const Eigen::Ref<const VecX>& delta) {
  auto it = map_.find(key);
  MVIO_ASSERT(it != map_.end(), "no variable {}", keyToString(key));
  MVIO_ASSERT(delta.size() == it->second->dim(), "step of size {} for variable {} of dim {}",
              delta.size(), keyToString(key), it->second->dim());
  const VecX d = delta;  // contiguous copy
  it->second->retract(d.data());
}

VecX Values::localCoordinates(Key key, const Values& other) const {
  const Concept& a = entry(key);
  const Concept& b = other.entry(key);
  MVIO_ASSERT(a.type() == b.type(), "variable {} has different types in the two sets",
              keyToString(key));
  VecX d(a.dim());
  a.local(b, d.data());
  return d;
}

}  // namespace mvio
