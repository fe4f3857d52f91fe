#pragma once
// DampedLeastSquares: the simplest backend and the baseline. Solves the unconstrained problem
// H x = −g by Cholesky, then clamps x into the bounds. The clamp is not the constrained
// optimum when H couples variables; general rows are ignored (enforcesInequalities = false), so
// a retargeter that needs them does not compile with this backend.

#include <Eigen/Cholesky>
#include <algorithm>

#include "retarget/qp/backend.hpp"

namespace retarget {

class DampedLeastSquares {
 public:
  static constexpr bool enforcesInequalities = false;

  DampedLeastSquares() = default;
  DampedLeastSquares(int variables, int inequalities = 0, int equalities = 0) {
    reserve(variables, inequalities, equalities);
  }

  void reserve(int variables, int /*inequalities*/, int /*equalities*/) {
    factor_.resize(variables, variables);
  }

  QpStatus solve(const QpProblem& p, QpSolution& s) noexcept {
    s.iterations = 1;
    if (!p.H.allFinite() || !p.g.allFinite() || p.lower.hasNaN() || p.upper.hasNaN())
      return finish(s, QpStatus::NonFiniteInput, p);
    if ((p.lower.array() > p.upper.array()).any()) return finish(s, QpStatus::InvalidBounds, p);
    factor_ = p.H;
    Eigen::LLT<Eigen::Ref<Eigen::MatrixXd>> llt(factor_);
    if (llt.info() != Eigen::Success) return finish(s, QpStatus::NotPositiveDefinite, p);
    s.x = -p.g;
    llt.solveInPlace(s.x);
    return finish(s, QpStatus::Optimal, p);
  }

 private:
  /// Clamps into the bounds (x = 0 clamped when the solve failed) and records the bounds hit.
  static QpStatus finish(QpSolution& s, QpStatus status, const QpProblem& p) {
    if (status != QpStatus::Optimal) s.x.setZero();
    for (Eigen::Index i = 0; i < s.x.size(); ++i) {
      const double lo = p.lower[i], hi = p.upper[i];
      BoundState state = BoundState::Free;
      if (!(s.x[i] > lo)) state = BoundState::Lower;
      if (!(s.x[i] < hi)) state = BoundState::Upper;
      if (status == QpStatus::InvalidBounds || status == QpStatus::NonFiniteInput)
        state = BoundState::Free;
      else
        s.x[i] = std::min(std::max(s.x[i], lo), hi);
      s.bounds[static_cast<std::size_t>(i)] = state;
    }
    s.boundMultipliers.setZero();
    s.status = status;
    return status;
  }

  Eigen::MatrixXd factor_;
};
static_assert(QpBackend<DampedLeastSquares>);

}  // namespace retarget
