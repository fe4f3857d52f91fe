// SO(3) toolbox and rotation-error maps: properties over uniformly random rotations (RapidCheck
// draws a seed; replay a failure with RC_PARAMS="seed=..."), plus the hard places of Sophus'
// fixtures: θ = 0, 1e-9, π − 1e-6 and π.

#include <rapidcheck/catch.h>
#include <catch2/catch.hpp>

#include <cmath>
#include <cstdint>
#include <limits>
#include <random>
#include <vector>

#include "retarget/lie/random.hpp"
#include "retarget/lie/rotation_error.hpp"
#include "retarget/lie/sin_cos.hpp"
#include "retarget/lie/so3.hpp"

using namespace retarget;

namespace {

std::mt19937_64 rngFromRapidCheck() {
  return std::mt19937_64(*rc::gen::arbitrary<std::uint64_t>());
}

const double kHardAngles[] = {0.0, 1e-9, 1e-4, 0.5, 2.0, kPi - 1e-6, kPi};

double maxAbs(const Matrix3& m) {
  return m.cwiseAbs().maxCoeff();
}

template <class ErrorMap>
void checkErrorMapBasics(double expectedNorm(double)) {
  rc::prop("zero at R* = R, and |E| follows its law of θ", [expectedNorm] {
    auto rng = rngFromRapidCheck();
    const Matrix3 r = randomRotation(rng);
    RC_ASSERT(ErrorMap::error(r, r).norm() < 1e-14);
    const double theta = uniformIn(rng, 1e-3, kPi - 1e-3);
    const Vector3 axis = randomUnitVector(rng);
    const Matrix3 desired = exp(theta * axis) * r;
    const Vector3 e = ErrorMap::error(desired, r);
    RC_ASSERT(std::abs(e.norm() - expectedNorm(theta)) < 1e-9);
    // World-aligned: the error points along the axis of R* Rᵀ (a frame mix-up would rotate it).
    RC_ASSERT((e.normalized() - axis).norm() < 1e-8);
  });
  // Near a half-turn the axis of R* Rᵀ is recovered from a matrix whose skew part vanishes
  // (sin θ → 0): the place where a map built on the skew part, or a log taken through acos,
  // loses its digits. θ = π − δ, δ from 1e-12 to 1e-2, and π itself.
  rc::prop("near π: |E| follows its law and points along the axis (±u at π)", [expectedNorm] {
    auto rng = rngFromRapidCheck();
    const Matrix3 r = randomRotation(rng);
    const bool exactlyPi = uniformUnit(rng) < 0.1;
    const double delta = exactlyPi ? 0.0 : std::pow(10.0, uniformIn(rng, -12.0, -2.0));
    const double theta = kPi - delta;
    const Vector3 axis = randomUnitVector(rng);
    const Matrix3 desired = exp(theta * axis) * r;
    const Vector3 e = ErrorMap::error(desired, r);
    // Measured over 2·10⁵ draws for each map: |E| within 1.8e-15 of its law, direction within
    // 4.4e-16.
    RC_ASSERT(std::abs(e.norm() - expectedNorm(theta)) < 1e-14);
    if (expectedNorm(theta) > 1e-6) {  // a direction to compare (not SkewVee's sin θ ≈ 0)
      const double along = e.normalized().dot(axis);
      const bool aligned =
          exactlyPi ? std::abs(std::abs(along) - 1.0) < 2e-15 : along > 1.0 - 2e-15;
      RC_ASSERT(aligned);
    }
  });
  rc::prop("first order: E(exp(εu) R, R) = εu + O(ε³)", [] {
    auto rng = rngFromRapidCheck();
    const Matrix3 r = randomRotation(rng);
    const Vector3 u = randomUnitVector(rng);
    const double eps = 1e-4;
    RC_ASSERT((ErrorMap::error(exp(eps * u) * r, r) - eps * u).norm() < 1e-12);
  });
  // Guards Retargeter::settle(), which backtracks on the potential: if E were not its gradient,
  // a step toward the step's fixed point could raise the potential and be refused.
  rc::prop("E is minus the gradient of the potential: P(exp(εw) R) − P(R) = −ε E·w + O(ε²)", [] {
    auto rng = rngFromRapidCheck();
    const Matrix3 r = randomRotation(rng);
    const Matrix3 desired = exp(uniformIn(rng, 1e-2, kPi - 1e-2) * randomUnitVector(rng)) * r;
    const Vector3 w = randomUnitVector(rng);
    const double eps = 1e-6;
    const double slope = (ErrorMap::potential(desired, exp(eps * w) * r) -
                          ErrorMap::potential(desired, exp(-eps * w) * r)) /
                         (2 * eps);
    RC_ASSERT(std::abs(slope + ErrorMap::error(desired, r).dot(w)) < 1e-7);
    RC_ASSERT(std::abs(ErrorMap::potential(r, r)) < 1e-14);
    RC_ASSERT(ErrorMap::potential(desired, r) > 0.0);
  });
}

}  // namespace

TEST_CASE("hat and vee are inverse, sk keeps the skew part", "[lie]") {
  rc::prop("vee(hat(w)) = w, hat(w) v = w × v", [] {
    auto rng = rngFromRapidCheck();
    const Vector3 w = randomUnitVector(rng) * uniformIn(rng, 0, 10);
    const Vector3 v = randomUnitVector(rng);
    RC_ASSERT((vee(hat(w)) - w).norm() == 0.0);
    RC_ASSERT((hat(w) * v - w.cross(v)).norm() < 1e-14);
    const Matrix3 sym = v * v.transpose();
    RC_ASSERT(maxAbs(sk(hat(w) + sym) - hat(w)) < 1e-15);
  });
}

TEST_CASE("exp gives rotations and inverts log", "[lie]") {
  rc::prop("exp(log(R)) = R for uniform R", [] {
    auto rng = rngFromRapidCheck();
    const Matrix3 r = randomRotation(rng);
    RC_ASSERT(maxAbs(exp(log(r)) - r) < 1e-13);
    RC_ASSERT(log(r).norm() <= kPi + 1e-15);
  });
  rc::prop("log(exp(w)) = w for |w| < π", [] {
    auto rng = rngFromRapidCheck();
    const Vector3 w = randomUnitVector(rng) * uniformIn(rng, 0.0, kPi - 1e-6);
    const Matrix3 r = exp(w);
    RC_ASSERT(maxAbs(r.transpose() * r - Matrix3::Identity()) < 1e-14);
    RC_ASSERT(std::abs(r.determinant() - 1.0) < 1e-14);
    RC_ASSERT((log(r) - w).norm() < 1e-9);
  });
  for (const double theta : kHardAngles) {
    CAPTURE(theta);
    const Vector3 axis = Vector3(1, -2, 3).normalized();
    const Matrix3 r = exp(theta * axis);
    const Vector3 w = log(r);
    // Near π the rotation vector is ±π·axis (both are the same rotation); compare rotations and
    // angles, which are unique.
    CHECK(std::abs(w.norm() - theta) < 1e-9);
    CHECK(maxAbs(exp(w) - r) < 1e-13);
    if (theta < 3.0) CHECK((w - theta * axis).norm() <= 1e-9 * std::max(1.0, theta));
    if (theta > 0) CHECK(std::abs(std::abs(w.normalized().dot(axis)) - 1.0) < 1e-9);
  }
  // exp keeps full relative precision at tiny angles (a 1 − cos θ formulation would not).
  const Vector3 tiny(1e-9, -2e-9, 3e-10);
  CHECK((log(exp(tiny)) - tiny).norm() < 1e-20);
  // Huge angles (a huge dt times a small rate, found by the fault stream): still a rotation
  // about the same axis, by θ mod 2π, never NaN from θ² or [w]×² overflowing.
  const Vector3 axis = Vector3(2, -1, 2).normalized();
  for (const double theta : {1e8 + 1.0, 1e12, 1e160, 1e300, 1.7e308}) {
    CAPTURE(theta);
    const Matrix3 r = exp(theta * axis);
    REQUIRE(r.allFinite());
    CHECK(maxAbs(r.transpose() * r - Matrix3::Identity()) < 1e-14);
    CHECK((r * axis - axis).norm() < 1e-12);  // the angle itself is lost to |w|'s round-off
  }
  CHECK(exp(Vector3(std::numeric_limits<double>::infinity(), 0, 0)).hasNaN());
}

TEST_CASE("sinCos agrees with libm", "[lie]") {
  // Guards forward kinematics' vectorised sines and cosines (reduction by π/2 in three parts,
  // the quadrant, the polynomials) against libm: arrays of any length, angles of every scale
  // up to far beyond the reduction's range (libm's there), and non-finite ones.
  rc::prop("within 2.3e-16 of std::sin and std::cos", [] {
    auto rng = rngFromRapidCheck();
    const int n = *rc::gen::inRange(0, 70);
    const double scale = std::pow(10.0, uniformIn(rng, -12.0, 7.0));
    std::vector<double> x(static_cast<std::size_t>(n)), s(x.size()), c(x.size());
    for (double& v : x) v = uniformIn(rng, -scale, scale);
    sinCos(x.data(), n, s.data(), c.data());
    for (int i = 0; i < n; ++i) {
      const std::size_t k = static_cast<std::size_t>(i);
      RC_ASSERT(std::abs(s[k] - std::sin(x[k])) <= 2.3e-16);
      RC_ASSERT(std::abs(c[k] - std::cos(x[k])) <= 2.3e-16);
    }
  });
  // Quadrant boundaries, where the reduction's k changes and r is near ±π/4, and special values.
  const double inf = std::numeric_limits<double>::infinity();
  std::vector<double> x = {0.0, -0.0, 1e-300, -5e-324, inf, -inf, std::nan(""), 1e5, -1e5, 1e5 + 1};
  for (int k = -40; k <= 40; ++k)
    for (const double d : {-1e-15, 0.0, 1e-15})
      x.push_back((k + 0.5) * kPi / 2 + d), x.push_back(k * kPi / 2 + d);
  std::vector<double> s(x.size()), c(x.size());
  sinCos(x.data(), static_cast<int>(x.size()), s.data(), c.data());
  for (std::size_t i = 0; i < x.size(); ++i) {
    CAPTURE(x[i]);
    if (!std::isfinite(x[i])) {
      CHECK(std::isnan(s[i]));
      CHECK(std::isnan(c[i]));
      continue;
    }
    CHECK(std::abs(s[i] - std::sin(x[i])) <= 2.3e-16);
    CHECK(std::abs(c[i] - std::cos(x[i])) <= 2.3e-16);
  }
}

TEST_CASE("quaternions: conversions round-trip and ±q are one rotation", "[lie]") {
  rc::prop("matrix → quaternion → matrix, log(q) = log(−q)", [] {
    auto rng = rngFromRapidCheck();
    const Quaternion q = randomQuaternion(rng);
    RC_ASSERT(std::abs(q.norm() - 1.0) < 1e-15);
    const Matrix3 r = q.toRotationMatrix();
    RC_ASSERT(maxAbs(Quaternion(r).toRotationMatrix() - r) < 1e-14);
    const Quaternion minus(-q.w(), -q.x(), -q.y(), -q.z());
    RC_ASSERT((logQuaternion(q) - logQuaternion(minus)).norm() < 1e-15);
    RC_ASSERT(maxAbs(exp(logQuaternion(q)) - r) < 1e-13);
  });
  // Scalar-first construction as in MVNX files.
  const Quaternion q = quaternionWxyz(std::cos(0.25), std::sin(0.25), 0, 0);
  CHECK(maxAbs(q.toRotationMatrix() - exp(Vector3(0.5, 0, 0))) < 1e-15);
  // URDF rpy: fixed-axis x then y then z.
  CHECK(maxAbs(rpy(0.1, 0.2, 0.3) - exp(Vector3(0, 0, 0.3)) * exp(Vector3(0, 0.2, 0)) *
                                        exp(Vector3(0.1, 0, 0))) < 1e-15);
}

TEST_CASE("random rotations are seedable and uniform", "[lie]") {
  std::mt19937_64 a(42), b(42);
  CHECK(maxAbs(randomRotation(a) - randomRotation(b)) == 0.0);
  // Haar measure: E[R] = 0 and E[trace R] = 0 (a sampler biased towards the identity fails).
  std::mt19937_64 rng(7);
  Matrix3 mean = Matrix3::Zero();
  const int n = 200000;
  for (int i = 0; i < n; ++i) mean += randomRotation(rng);
  mean /= n;
  CHECK(maxAbs(mean) < 0.01);  // each entry has standard deviation 1/sqrt(3n) ≈ 0.0013
  // The angle θ has density (1 − cos θ)/π: P(θ < π/2) = 1/2 − 1/π.
  int small = 0;
  for (int i = 0; i < n; ++i) small += log(randomRotation(rng)).norm() < kPi / 2;
  CHECK(std::abs(double(small) / n - (0.5 - 1.0 / kPi)) < 0.005);
}

TEST_CASE("rotation-error maps: SkewVee", "[lie][error]") {
  checkErrorMapBasics<SkewVee>([](double t) { return std::sin(t); });
  // The paper's map stops pulling at a half-turn: the reason LogMap exists.
  const Matrix3 r = exp(Vector3(0.3, 0.2, 0.1));
  CHECK(SkewVee::error(exp(kPi * Vector3::UnitZ()) * r, r).norm() < 1e-15);
}

TEST_CASE("rotation-error maps: LogMap", "[lie][error]") {
  checkErrorMapBasics<LogMap>([](double t) { return t; });
  const Matrix3 r = exp(Vector3(0.3, 0.2, 0.1));
  CHECK(std::abs(LogMap::error(exp(kPi * Vector3::UnitZ()) * r, r).norm() - kPi) < 1e-12);
  // LogMap takes the skew part (and a series below sin θ = 0.1) under a quarter turn; it must
  // be the same map as log() through the quaternion at every scale: across the series' end
  // (θ ≈ 0.1), the switch at θ = π/2 and up to π, to 4e-15 relative (measured: 1.1e-15).
  // Stopping the series before its x¹² term shows as 1.7e-14 relative near θ = 0.1.
  rc::prop("equals log(R* Rᵀ) from 1e-12 rad to π", [] {
    auto rng = rngFromRapidCheck();
    const Matrix3 current = randomRotation(rng);
    const double pick = uniformIn(rng, 0.0, 1.0);
    const double theta = pick < 0.4   ? std::pow(10.0, uniformIn(rng, -12.0, 0.0))
                         : pick < 0.6 ? uniformIn(rng, 0.095, 0.105)
                         : pick < 0.8 ? kPi / 2 + uniformIn(rng, -1e-6, 1e-6)
                                      : uniformIn(rng, 0.0, kPi);
    const Matrix3 desired = exp(theta * randomUnitVector(rng)) * current;
    const Vector3 viaQuaternion = log(desired * current.transpose());
    RC_ASSERT((LogMap::error(desired, current) - viaQuaternion).norm() <= 4e-15 * theta + 1e-300);
  });
}

TEST_CASE("rotation-error maps: QuaternionError", "[lie][error]") {
  checkErrorMapBasics<QuaternionError>([](double t) { return 2.0 * std::sin(t / 2.0); });
  const Matrix3 r = exp(Vector3(0.3, 0.2, 0.1));
  CHECK(std::abs(QuaternionError::error(exp(kPi * Vector3::UnitZ()) * r, r).norm() - 2.0) < 1e-12);
}

TEST_CASE("angleBetween is the geodesic distance", "[lie]") {
  rc::prop("angleBetween(exp(θu) R, R) = θ", [] {
    auto rng = rngFromRapidCheck();
    const Matrix3 r = randomRotation(rng);
    const double theta = uniformIn(rng, 0.0, kPi);
    RC_ASSERT(std::abs(angleBetween(exp(theta * randomUnitVector(rng)) * r, r) - theta) < 1e-9);
  });
}
