#pragma once
// SO(3) toolbox: hat/vee, the skew part sk, the exponential and logarithm maps, quaternion
// conversions and a geodesic angle. Conventions (design.md §2): a rotation A_R_B maps coordinates
// in B to A; sk(A) = (A − Aᵀ)/2; vee(hat(w)) = w.

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cmath>

namespace retarget {

using Vector3 = Eigen::Vector3d;
using Matrix3 = Eigen::Matrix3d;
using Quaternion = Eigen::Quaterniond;

inline constexpr double kPi = 3.14159265358979323846;

/// hat(w) = [w]×, the skew matrix with hat(w) v = w × v.
inline Matrix3 hat(const Vector3& w) {
  Matrix3 m;
  m << 0.0, -w.z(), w.y(),  //
      w.z(), 0.0, -w.x(),   //
      -w.y(), w.x(), 0.0;
  return m;
}

/// vee: the inverse of hat on skew matrices; on any matrix it reads the skew part's vector
/// from the off-diagonal entries, vee(M) = vee(sk(M)).
inline Vector3 vee(const Matrix3& m) {
  return Vector3(m(2, 1) - m(1, 2), m(0, 2) - m(2, 0), m(1, 0) - m(0, 1)) * 0.5;
}

/// sk(A) = (A − Aᵀ)/2, the skew-symmetric part.
inline Matrix3 sk(const Matrix3& a) {
  return (a - a.transpose()) * 0.5;
}

/// Rotation by angle `angle` about the unit axis `axis` (Rodrigues' formula).
inline Matrix3 axisAngle(const Vector3& axis, double angle) {
  const double s = std::sin(angle), c = std::cos(angle), t = 1.0 - c;
  const double x = axis.x(), y = axis.y(), z = axis.z();
  Matrix3 r;
  r << t * x * x + c, t * x * y - s * z, t * x * z + s * y,  //
      t * x * y + s * z, t * y * y + c, t * y * z - s * x,   //
      t * x * z - s * y, t * y * z + s * x, t * z * z + c;
  return r;
}

/// exp: so(3) → SO(3), exp(hat(w)) = I + sinθ/θ [w]× + (1 − cosθ)/θ² [w]×², θ = |w|.
/// Taylor series below θ = 1e-4 keep full precision at the origin.
inline Matrix3 exp(const Vector3& w) {
  const double theta2 = w.squaredNorm();
  if (!(theta2 < 1e16)) {  // θ > 1e8 (or |w|² overflowed): reduce θ modulo 2π first, or
    // [w]×² and θ² overflow to ∞ and the result is NaN; no precision is lost that θ still had
    const double theta = w.stableNorm();
    if (!std::isfinite(theta)) return Matrix3::Constant(std::nan(""));  // w itself not finite
    return exp(w * (std::fmod(theta, 2.0 * kPi) / theta));
  }
  const double theta = std::sqrt(theta2);
  double a, b;  // sinθ/θ and (1 − cosθ)/θ²
  if (theta < 1e-4) {
    a = 1.0 - theta2 / 6.0;
    b = 0.5 - theta2 / 24.0;
  } else {
    a = std::sin(theta) / theta;
    b = (1.0 - std::cos(theta)) / theta2;
  }
  const Matrix3 k = hat(w);
  return Matrix3::Identity() + a * k + b * (k * k);
}

/// Rotation vector of a unit quaternion, with |result| = θ ∈ [0, π]. The quaternion is taken
/// in the hemisphere w ≥ 0, so q and −q give the same answer.
inline Vector3 logQuaternion(const Quaternion& q) {
  const double sign = q.w() < 0.0 ? -1.0 : 1.0;
  const double w = sign * q.w();
  const Vector3 v = sign * q.vec();
  const double n = v.norm();
  // θ = 2 atan2(n, w); near n = 0 use the series of 2 atan(n/w)/n to keep the ratio exact.
  const double scale =
      n < 1e-8 ? 2.0 / w * (1.0 - n * n / (3.0 * w * w)) : 2.0 * std::atan2(n, w) / n;
  return scale * v;
}

/// log: SO(3) → so(3) as a rotation vector, accurate near θ = 0 and near θ = π. It goes
/// through the quaternion (Shepperd's method, as Eigen implements it), which avoids the
/// ill-conditioned acos of the trace and the 0/0 of the skew part at π.
inline Vector3 log(const Matrix3& r) {
  return logQuaternion(Quaternion(r));
}

/// Geodesic angle between two rotations, in [0, π].
inline double angleBetween(const Matrix3& a, const Matrix3& b) {
  return log(a * b.transpose()).norm();
}

/// The angle between two vectors, in [0, π]: atan2(|a × b|, a · b), accurate near 0 and π
/// (where the acos of the normalised dot product is not); the vectors need not be unit.
inline double angleBetweenVectors(const Vector3& a, const Vector3& b) {
  return std::atan2(a.cross(b).norm(), a.dot(b));
}

/// Quaternion from scalar-first components (w, x, y, z), the order of MVNX and of mapping files.
inline Quaternion quaternionWxyz(double w, double x, double y, double z) {
  return Quaternion(w, x, y, z);
}

/// Rotation from roll, pitch, yaw about fixed x, y, z axes (URDF's `rpy`):
/// R = Rz(yaw) · Ry(pitch) · Rx(roll).
inline Matrix3 rpy(double roll, double pitch, double yaw) {
  return axisAngle(Vector3::UnitZ(), yaw) * axisAngle(Vector3::UnitY(), pitch) *
         axisAngle(Vector3::UnitX(), roll);
}

/// Largest entry of |RᵀR − I| for a matrix taken as a rotation (input checks everywhere).
inline constexpr double kRotationTolerance = 1e-6;
/// How far from 1 the norm of a quaternion read from a file or given for calibration may be
/// (files keep 6 to 9 digits); within it, the quaternion is normalised.
inline constexpr double kUnitQuaternionTolerance = 1e-3;
/// The same for a streamed target (Retargeter::setTarget): suits stream single-precision
/// values, often unnormalised; beyond 10 % the sample is a glitch, not round-off.
inline constexpr double kStreamedQuaternionTolerance = 0.1;

/// Whether R is a finite rotation matrix: orthonormal within `tolerance`, determinant > 0.
inline bool isRotation(const Matrix3& R, double tolerance = kRotationTolerance) {
  return R.allFinite() &&
         (R.transpose() * R - Matrix3::Identity()).cwiseAbs().maxCoeff() <= tolerance &&
         R.determinant() > 0.0;
}

/// Whether q is finite with a norm within `tolerance` of 1.
inline bool isUnitQuaternion(const Quaternion& q, double tolerance = kUnitQuaternionTolerance) {
  const double norm = q.norm();
  return std::isfinite(norm) && std::abs(norm - 1.0) <= tolerance;
}

/// Projects a matrix that is a rotation up to round-off back onto SO(3) (through a normalised
/// quaternion); used to stop drift after many integrated steps. Not for arbitrary matrices.
inline Matrix3 orthonormalize(const Matrix3& m) {
  return Quaternion(m).normalized().toRotationMatrix();
}

}  // namespace retarget
