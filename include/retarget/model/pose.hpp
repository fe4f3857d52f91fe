#pragma once
// A rigid transform aMb = (a_R_b, a_p_b): maps coordinates in frame b to frame a. Kept as a
// rotation matrix and a translation rather than a 4×4 matrix: composing two costs 36 + 9
// multiplications instead of 64.

#include "retarget/lie/so3.hpp"

namespace retarget {

struct Pose {
  Matrix3 R = Matrix3::Identity();
  Vector3 p = Vector3::Zero();

  static Pose identity() { return {}; }

  /// aMc = aMb * bMc.
  Pose operator*(const Pose& other) const { return {R * other.R, p + R * other.p}; }
  /// A point given in b, expressed in a.
  Vector3 act(const Vector3& point) const { return p + R * point; }
  Pose inverse() const { return {R.transpose(), -(R.transpose() * p)}; }
};

}  // namespace retarget
