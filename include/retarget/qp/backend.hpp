#pragma once
// What a QP backend offers, so that the retargeter takes it as a compile-time policy and
// another solver plugs in through an adapter:
//   - reserve(n, inequalities, equalities): size every buffer once (may allocate);
//   - solve(problem, solution) noexcept: no allocation, no exception; returns the status, also
//     stored in solution.status with the iteration count and the active set;
//   - enforcesInequalities: whether A x ≤ b and C x = d are honoured (a backend that cannot must
//     say so, so that a retargeter with constraints that need them fails to compile).

#include <concepts>

#include "retarget/qp/problem.hpp"

namespace retarget {

template <class B>
concept QpBackend = requires(B backend, const QpProblem& problem, QpSolution& solution, int n) {
  backend.reserve(n, n, n);
  { backend.solve(problem, solution) }
  noexcept->std::same_as<QpStatus>;
  { B::enforcesInequalities } -> std::convertible_to<bool>;
};

}  // namespace retarget
