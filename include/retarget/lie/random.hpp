#pragma once
// Seedable, uniformly distributed rotations (Haar measure on SO(3)), reproducible across
// standard libraries: the unit-interval draws are made from the generator's raw bits here, not
// by std::uniform_real_distribution, whose output differs between implementations.

#include <cmath>
#include <cstdint>
#include <random>

#include "retarget/lie/so3.hpp"

namespace retarget {

/// A uniform double in [0, 1) from the top 53 bits of a 64-bit generator.
template <class Generator>
double uniformUnit(Generator& gen) {
  static_assert(Generator::min() == 0 && Generator::max() == ~std::uint64_t{0},
                "uniformUnit needs a full-range 64-bit generator such as std::mt19937_64");
  return static_cast<double>(gen() >> 11) * 0x1.0p-53;
}

/// A uniform double in [lo, hi).
template <class Generator>
double uniformIn(Generator& gen, double lo, double hi) {
  return lo + (hi - lo) * uniformUnit(gen);
}

/// A uniformly random unit quaternion (Shoemake, "Uniform random rotations", Graphics Gems III).
template <class Generator>
Quaternion randomQuaternion(Generator& gen) {
  const double u1 = uniformUnit(gen), u2 = uniformUnit(gen), u3 = uniformUnit(gen);
  const double a = std::sqrt(1.0 - u1), b = std::sqrt(u1);
  return Quaternion(b * std::cos(2.0 * kPi * u3), a * std::sin(2.0 * kPi * u2),
                    a * std::cos(2.0 * kPi * u2), b * std::sin(2.0 * kPi * u3));
}

/// A uniformly random rotation matrix.
template <class Generator>
Matrix3 randomRotation(Generator& gen) {
  return randomQuaternion(gen).toRotationMatrix();
}

/// A uniformly random unit vector.
template <class Generator>
Vector3 randomUnitVector(Generator& gen) {
  const double z = uniformIn(gen, -1.0, 1.0), phi = uniformIn(gen, 0.0, 2.0 * kPi);
  const double r = std::sqrt(1.0 - z * z);
  return Vector3(r * std::cos(phi), r * std::sin(phi), z);
}

}  // namespace retarget
