#pragma once
// Rotation-error maps E(R*, R) ∈ R³, world-aligned, zero exactly when R = R*. The retargeting
// law V + K E = 0 (DESIGN §2.3) drives E to zero; the three maps agree to first order near the
// identity (E ≈ θ·axis of R* Rᵀ) and differ far from it:
//   SkewVee          vee(sk(R* Rᵀ)), the source paper's choice; |E| = sin θ, so it stops pulling
//                    at θ = π (a wrong heading at start is never corrected).
//   LogMap           log(R* Rᵀ), the geodesic; |E| = θ up to π.
//   QuaternionError  2·vec(q) of the error quaternion in the w ≥ 0 hemisphere; |E| = 2 sin(θ/2),
//                    monotone up to π and cheaper than the log.

#include <concepts>

#include "retarget/lie/so3.hpp"

namespace retarget {

/// A rotation-error policy: a type with a static `error(desired, current)`.
template <class T>
concept RotationError = requires(const Matrix3& desired, const Matrix3& current) {
  { T::error(desired, current) } -> std::convertible_to<Vector3>;
};

struct SkewVee {
  static Vector3 error(const Matrix3& desired, const Matrix3& current) {
    return vee(desired * current.transpose());  // vee reads sk(·) from the off-diagonals
  }
};
static_assert(RotationError<SkewVee>);

struct LogMap {
  static Vector3 error(const Matrix3& desired, const Matrix3& current) {
    return log(desired * current.transpose());
  }
};
static_assert(RotationError<LogMap>);

struct QuaternionError {
  static Vector3 error(const Matrix3& desired, const Matrix3& current) {
    const Quaternion q(desired * current.transpose());
    return (q.w() < 0.0 ? -2.0 : 2.0) * q.vec();
  }
};
static_assert(RotationError<QuaternionError>);

}  // namespace retarget
