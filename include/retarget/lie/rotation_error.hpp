#pragma once
// Rotation-error maps E(R*, R) ∈ R³, world-aligned, zero exactly when R = R*. The retargeting
// law V + K E = 0 (design.md §2.3) drives E to zero; the three maps agree to first order near the
// identity (E ≈ θ·axis of R* Rᵀ) and differ far from it:
//   SkewVee          vee(sk(R* Rᵀ)), the source paper's choice; |E| = sin θ, so it stops pulling
//                    at θ = π (a wrong heading at start is never corrected).
//   LogMap           log(R* Rᵀ), the geodesic; |E| = θ up to π.
//   QuaternionError  2·vec(q) of the error quaternion in the w ≥ 0 hemisphere; |E| = 2 sin(θ/2),
//                    monotone up to π and cheaper than the log.
// Each map is also the gradient of a potential P(θ) of the angle θ between R* and R (dP/dθ =
// |E|): turning R by a small world rotation ε changes P by −E·ε. The retargeting step's fixed
// points are thus the stationary points of Σ w K P (K the links' gains), which
// Retargeter::settle() descends.

#include <cmath>
#include <concepts>

#include "retarget/lie/so3.hpp"

namespace retarget {

/// A rotation-error policy: a type with a static `error(desired, current)`.
template <class T>
concept RotationError = requires(const Matrix3& desired, const Matrix3& current) {
  { T::error(desired, current) } -> std::convertible_to<Vector3>;
};

/// One that also gives the potential its error is the gradient of (see above): what
/// Retargeter::settle() backtracks on; without it, settle() iterates the plain step.
template <class T>
concept RotationErrorWithPotential = RotationError<T> &&
    requires(const Matrix3& desired, const Matrix3& current) {
  { T::potential(desired, current) } -> std::convertible_to<double>;
};

struct SkewVee {
  static Vector3 error(const Matrix3& desired, const Matrix3& current) {
    return vee(desired * current.transpose());  // vee reads sk(·) from the off-diagonals
  }
  /// 1 − cos θ (dP/dθ = sin θ).
  static double potential(const Matrix3& desired, const Matrix3& current) {
    return 0.5 * (3.0 - (desired * current.transpose()).trace());
  }
};
static_assert(RotationErrorWithPotential<SkewVee>);

struct LogMap {
  /// log(R* Rᵀ). Below a quarter turn (cos θ > 0), from the skew part alone: vee(sk(R* Rᵀ)) =
  /// sin θ · u, so E = (θ / sin θ) · vee(sk) with θ = asin(sin θ); up to sin θ = 0.1 (5.7°, most
  /// links of a tracked posture) the ratio asin(x)/x is its series, exact to round-off, and no
  /// atan2 or square root is taken (the log maps of a tick are a visible share of a step through
  /// the quaternion: CHANGELOG.md). From there, atan2; from a quarter turn on, the quaternion,
  /// accurate up to π.
  static Vector3 error(const Matrix3& desired, const Matrix3& current) {
    const Matrix3 m = desired * current.transpose();
    const double cosine = 0.5 * (m.trace() - 1.0);
    if (!(cosine > 0.0)) return log(m);
    const Vector3 s = vee(m);  // sin θ · u
    const double x2 = s.squaredNorm();
    if (x2 < 1e-2) {
      // asin(x)/x = Σ (2n)! / (4ⁿ (n!)² (2n + 1)) x²ⁿ; the first term left out (n = 8,
      // 0.0116 x¹⁶) is below 1.2e-18 here, under round-off.
      constexpr double c1 = 1.0 / 6.0, c2 = 3.0 / 40.0, c3 = 5.0 / 112.0, c4 = 35.0 / 1152.0,
                       c5 = 63.0 / 2816.0, c6 = 231.0 / 13312.0, c7 = 143.0 / 10240.0;
      const double ratio =
          1.0 + x2 * (c1 + x2 * (c2 + x2 * (c3 + x2 * (c4 + x2 * (c5 + x2 * (c6 + x2 * c7))))));
      return ratio * s;
    }
    const double x = std::sqrt(x2);
    return (std::atan2(x, cosine) / x) * s;
  }
  /// θ²/2 (dP/dθ = θ).
  static double potential(const Matrix3& desired, const Matrix3& current) {
    return 0.5 * error(desired, current).squaredNorm();
  }
};
static_assert(RotationErrorWithPotential<LogMap>);

struct QuaternionError {
  static Vector3 error(const Matrix3& desired, const Matrix3& current) {
    const Quaternion q(desired * current.transpose());
    return (q.w() < 0.0 ? -2.0 : 2.0) * q.vec();
  }
  /// 4 (1 − cos(θ/2)) (dP/dθ = 2 sin(θ/2)).
  static double potential(const Matrix3& desired, const Matrix3& current) {
    const Quaternion q(desired * current.transpose());
    return 4.0 * (1.0 - std::abs(q.w()) / q.norm());
  }
};
static_assert(RotationErrorWithPotential<QuaternionError>);

}  // namespace retarget
