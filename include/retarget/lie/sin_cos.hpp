#pragma once
// sinCos: the sines and cosines of an array of angles in one pass that the compiler vectorises,
// where a libm call per angle cannot be: forward kinematics needs one pair per joint, and a libm
// call per joint was a large share of it (CHANGELOG.md).

#include <cmath>

namespace retarget {

/// s[i] = sin(x[i]) and c[i] = cos(x[i]) for i < n, within 2.3e-16 of libm (tests/test_so3.cpp).
/// An array with an angle beyond ±1e5 rad, or a non-finite one, goes to libm. (The sign of a
/// zero is not kept: sin(−0) is +0 here.) Vectorised by GCC at -O3; at -O2 a scalar loop.
inline void sinCos(const double* x, int n, double* s, double* c) noexcept {
  // x = k π/2 + r with |r| ≤ π/4 (Cody–Waite: π/2 in three parts, the first two short enough
  // that their products with k are exact), then Taylor series of sin r and cos r to degree 17
  // and 18 (the first term left out is below 1e-19 at π/4), and the quadrant k mod 4 picks and
  // signs them. The quadrant is an int: this also holds under -ffast-math, which would fold the
  // usual add-and-subtract rounding trick away.
  constexpr double twoOverPi = 0.636619772367581343076;
  constexpr double p1 = 1.57079625129699707031, p2 = 7.54978941586159635335e-8,
                   p3 = 5.39030285815811905290e-15;
  constexpr double s1 = -1.0 / 6, s2 = 1.0 / 120, s3 = -1.0 / 5040, s4 = 1.0 / 362880,
                   s5 = -1.0 / 39916800, s6 = 1.0 / 6227020800, s7 = -1.0 / 1307674368000,
                   s8 = 1.0 / 355687428096000;
  constexpr double c2 = 1.0 / 24, c3 = -1.0 / 720, c4 = 1.0 / 40320, c5 = -1.0 / 3628800,
                   c6 = 1.0 / 479001600, c7 = -1.0 / 87178291200, c8 = 1.0 / 20922789888000,
                   c9 = -1.0 / 6402373705728000;
  constexpr double limit = 1e5;
  // The range check first, on its own: a comparison inside the loop below would keep GCC from
  // vectorising it (an ordered comparison may trap on NaN, so it is not if-converted).
  bool inRange = true;
  for (int i = 0; i < n; ++i) inRange &= std::abs(x[i]) <= limit;
  if (!inRange) {  // rare: a huge or non-finite angle
    for (int i = 0; i < n; ++i) {
      s[i] = std::sin(x[i]);
      c[i] = std::cos(x[i]);
    }
    return;
  }
  // No condition in the loop: the quadrant picks and signs the two series by arithmetic with
  // exact 0/1 factors.
  for (int i = 0; i < n; ++i) {
    const double v = x[i] * twoOverPi;
    const int quadrant = static_cast<int>(v + std::copysign(0.5, v));
    const double k = quadrant;
    const double r = ((x[i] - k * p1) - k * p2) - k * p3;
    const double r2 = r * r;
    const double sr =
        r +
        r * r2 *
            (s1 + r2 * (s2 + r2 * (s3 + r2 * (s4 + r2 * (s5 + r2 * (s6 + r2 * (s7 + r2 * s8)))))));
    const double cr =
        1.0 - 0.5 * r2 +
        r2 * r2 *
            (c2 + r2 * (c3 + r2 * (c4 + r2 * (c5 + r2 * (c6 + r2 * (c7 + r2 * (c8 + r2 * c9)))))));
    // Quadrant m = k mod 4: sin x = (sr, cr, −sr, −cr)[m], cos x = (cr, −sr, −cr, sr)[m].
    const double swap = quadrant & 1, negateSin = (quadrant >> 1) & 1,
                 negateCos = ((quadrant + 1) >> 1) & 1;
    s[i] = (1.0 - 2.0 * negateSin) * (swap * cr + (1.0 - swap) * sr);
    c[i] = (1.0 - 2.0 * negateCos) * (swap * sr + (1.0 - swap) * cr);
  }
}

}  // namespace retarget
