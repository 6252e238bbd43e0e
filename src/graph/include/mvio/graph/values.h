#pragma once
/// A set of variables of mixed manifold types, keyed by Key.
///
/// Any type with Manifold<T> traits (core/manifold.h: kDim, retract, local) can be stored.
/// The graph layer sees only dimensions and tangent vectors; typed access is for
/// factors.
#include <map>
#include <memory>
#include <typeinfo>

#include <mvio/core/assert.h>
#include <mvio/core/manifold.h>
#include <mvio/core/types.h>
#include <mvio/graph/key.h>

namespace mvio {

class Values {
 public:
  Values() = default;
  Values(const Values& other);
  Values& operator=(const Values& other);
  Values(Values&&) noexcept = default;
  Values& operator=(Values&&) noexcept = default;

  /// Adds a variable; InvariantError if `key` exists.
  template <class T>
  void insert(Key key, const T& value) {
    const bool inserted = map_.emplace(key, std::make_unique<Model<T>>(value)).second;
    MVIO_ASSERT(inserted, "variable {} already exists", keyToString(key));
  }
  /// Replaces a variable of the same type; InvariantError if missing or of another type.
  template <class T>
  void update(Key key, const T& value) {
    modelAt<T>(key).value = value;
  }
  template <class T>
  const T& at(Key key) const {
    return const_cast<Values*>(this)->modelAt<T>(key).value;
  }

  bool exists(Key key) const { return map_.count(key) > 0; }
  std::size_t size() const { return map_.size(); }
  void erase(Key key);
  /// Sets this set's entry `key` to a copy of `from`'s (inserting it if absent).
  void copyEntry(Key key, const Values& from);
  /// Inserts every variable of `other` (InvariantError if one exists already).
  void insertAll(const Values& other);
  /// Tangent dimension of a variable.
  int dim(Key key) const { return entry(key).dim(); }

  /// x(key) <- retract(x(key), delta), delta of the variable's dimension.
  void retractInPlace(Key key, const Eigen::Ref<const VecX>& delta);
  /// local(this(key), other(key)), the tangent vector from this value to `other`'s.
  VecX localCoordinates(Key key, const Values& other) const;

  /// Keys in increasing order.
  template <class F>
  void forEachKey(F&& f) const {
    for (const auto& kv : map_) f(kv.first);
  }

 private:
  struct Concept {
    virtual ~Concept() = default;
    virtual std::unique_ptr<Concept> clone() const = 0;
    virtual int dim() const = 0;
    virtual void retract(const double* d) = 0;
    virtual void local(const Concept& other, double* out) const = 0;
    virtual const std::type_info& type() const = 0;
  };
  template <class T>
  struct Model final : Concept {
    explicit Model(const T& v) : value(v) {}
    std::unique_ptr<Concept> clone() const override { return std::make_unique<Model>(value); }
    int dim() const override { return Manifold<T>::kDim; }
    void retract(const double* d) override {
      value = Manifold<T>::retract(value, Eigen::Map<const VecN<Manifold<T>::kDim>>(d));
    }
    void local(const Concept& other, double* out) const override {
      Eigen::Map<VecN<Manifold<T>::kDim>> dst(out);
      dst = Manifold<T>::local(value, static_cast<const Model&>(other).value);
    }
    const std::type_info& type() const override { return typeid(T); }
    T value;
  };

  const Concept& entry(Key key) const;
  template <class T>
  Model<T>& modelAt(Key key) {
    auto it = map_.find(key);
    MVIO_ASSERT(it != map_.end(), "no variable {}", keyToString(key));
    MVIO_ASSERT(it->second->type() == typeid(T), "variable {} is a {}, not a {}", keyToString(key),
                it->second->type().name(), typeid(T).name());
    return static_cast<Model<T>&>(*it->second);
  }

  std::map<Key, std::unique_ptr<Concept>> map_;
};

}  // namespace mvio
