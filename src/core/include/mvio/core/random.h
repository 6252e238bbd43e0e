#pragma once
/// Random draws that are the same with every compiler.

#include <random>

#include <mvio/core/types.h>

namespace mvio {

/// Three draws of `n01` (a standard normal distribution) as a vector, drawn in a fixed order:
/// z, then y, then x. Written as `Vec3(n01(rng), n01(rng), n01(rng))` the order is unspecified
/// (g++ and clang differ), and so would be every simulated stream; this order is the one g++
/// gave, so seeds keep the data they had. `n01` is passed in because it holds state between
/// draws (its generator makes normals in pairs).
template <class Engine>
Vec3 normal3ZYX(Engine& rng, std::normal_distribution<double>& n01) {
  const double z = n01(rng);
  const double y = n01(rng);
  const double x = n01(rng);
  return Vec3(x, y, z);
}

}  // namespace mvio
