#pragma once
// The quadratic program every backend solves:
//
//   minimise ½ xᵀHx + gᵀx   subject to   lower ≤ x ≤ upper,   A x ≤ b,   C x = d,
//
// with H symmetric positive definite. Bounds are kept apart from the general rows (as DAQP
// does) because a backend can treat an active bound as a fixed variable instead of a dense
// row. Infinite bounds are allowed; lower == upper fixes a variable.
//
// Multipliers follow one sign convention, the Lagrangian
//   ½ xᵀHx + gᵀx + λᵀ(Ax − b) + μᵀ(Cx − d) + zᵀ-terms for the bounds,
// so that stationarity reads H x + g + Aᵀλ + Cᵀμ + z = 0 with λ ≥ 0, z_i ≥ 0 at an upper bound,
// z_i ≤ 0 at a lower bound and z_i = 0 for a variable strictly inside its bounds.

#include <Eigen/Core>
#include <cstdint>
#include <limits>
#include <vector>

namespace retarget {

struct QpProblem {
  Eigen::MatrixXd H;
  Eigen::VectorXd g;
  Eigen::VectorXd lower, upper;
  Eigen::MatrixXd A;  // general inequality rows
  Eigen::VectorXd b;
  Eigen::MatrixXd C;  // equality rows
  Eigen::VectorXd d;

  QpProblem() = default;
  QpProblem(int variables, int inequalities, int equalities) {
    resize(variables, inequalities, equalities);
  }

  /// Sizes every member (set-up time: this allocates) and resets the bounds to ±∞ and the rows
  /// to 0.
  void resize(int variables, int inequalities, int equalities) {
    const double inf = std::numeric_limits<double>::infinity();
    H.setZero(variables, variables);
    g.setZero(variables);
    lower.setConstant(variables, -inf);
    upper.setConstant(variables, inf);
    A.setZero(inequalities, variables);
    b.setZero(inequalities);
    C.setZero(equalities, variables);
    d.setZero(equalities);
  }

  int variables() const { return static_cast<int>(g.size()); }
  int inequalities() const { return static_cast<int>(A.rows()); }
  int equalities() const { return static_cast<int>(C.rows()); }
};

enum class QpStatus : std::uint8_t {
  Optimal,              // KKT conditions hold to the solver's tolerances
  Infeasible,           // no x satisfies the constraints; see the backend for what x then holds
  IterationLimit,       // stopped at the iteration bound; x satisfies the working set only
  NonFiniteInput,       // NaN in H, g, A, b, C, d or the bounds, or ±∞ where it cannot be
  NotPositiveDefinite,  // H (restricted to the free variables) failed its Cholesky factorisation
  InvalidBounds,        // lower > upper for some variable
  InvalidProblem,       // inconsistent sizes or structure (TreeQpProblem::structureError)
};

inline const char* toString(QpStatus status) {
  switch (status) {
    case QpStatus::Optimal:
      return "optimal";
    case QpStatus::Infeasible:
      return "infeasible";
    case QpStatus::IterationLimit:
      return "iteration limit";
    case QpStatus::NonFiniteInput:
      return "non-finite input";
    case QpStatus::NotPositiveDefinite:
      return "not positive definite";
    case QpStatus::InvalidBounds:
      return "invalid bounds";
    case QpStatus::InvalidProblem:
      return "invalid problem";
  }
  return "unknown";
}

/// Where each variable stands with respect to its bounds at the solution.
enum class BoundState : std::int8_t { Free = 0, Lower = -1, Upper = 1, Fixed = 2 };

struct QpSolution {
  Eigen::VectorXd x;
  Eigen::VectorXd inequalityMultipliers;  // λ, one per row of A
  Eigen::VectorXd equalityMultipliers;    // μ, one per row of C
  Eigen::VectorXd boundMultipliers;       // z, one per variable
  std::vector<BoundState> bounds;         // active set: bounds
  std::vector<char> activeRows;           // active set: rows of A (1 = active)
  QpStatus status = QpStatus::Optimal;
  int iterations = 0;

  QpSolution() = default;
  QpSolution(int variables, int inequalities, int equalities) {
    resize(variables, inequalities, equalities);
  }
  void resize(int variables, int inequalities, int equalities) {
    x.setZero(variables);
    inequalityMultipliers.setZero(inequalities);
    equalityMultipliers.setZero(equalities);
    boundMultipliers.setZero(variables);
    bounds.assign(static_cast<std::size_t>(variables), BoundState::Free);
    activeRows.assign(static_cast<std::size_t>(inequalities), 0);
  }
};

}  // namespace retarget
