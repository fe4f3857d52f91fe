#pragma once
// The warm start the two active-set solvers share (ActiveSet, TreeActiveSet): where a variable
// starts, given the bounds of the new problem and the previous solution.

#include <cmath>

#include "retarget/qp/problem.hpp"

namespace retarget::detail {

/// A box wide enough for the warm start's guess. In a box narrower than about a millionth of
/// its bounds' size (the retargeter's joints over a dt of 10⁶ s and more) every point is
/// optimal to within the tolerances, and a guessed vertex would be kept where the exact
/// optimum lies inside (its multipliers are below the tolerance) — harmless to the QP, but a
/// caller that scales x by 1 / width (dt) would move far; there, no guess: the solve decides.
inline bool wideBox(double lower, double upper) {
  return upper - lower > 1e-6 * (1.0 + std::abs(lower) + std::abs(upper));
}

/// The state a variable starts a solve in: Fixed when lower == upper; warm, the bound it was
/// active on before (if still finite), or a bound that moved past its previous value x (a joint
/// reaching its limit: likely active now); else Free.
inline BoundState startState(double lower, double upper, bool warm, BoundState previous, double x) {
  if (lower == upper) return BoundState::Fixed;
  if (!warm) return BoundState::Free;
  if (previous == BoundState::Lower && std::isfinite(lower)) return BoundState::Lower;
  if (previous == BoundState::Upper && std::isfinite(upper)) return BoundState::Upper;
  if (x > upper && wideBox(lower, upper)) return BoundState::Upper;
  if (x < lower && wideBox(lower, upper)) return BoundState::Lower;
  return BoundState::Free;
}

}  // namespace retarget::detail
