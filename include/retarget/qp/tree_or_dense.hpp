#pragma once
// TreeOrDense<Dense>: a QP backend that solves a bounds-only step on the kinematic tree
// (TreeActiveSet: O(bodies) per solve, H never formed) and every other problem with Dense.
// A policy like any backend: Retargeter<ErrorMap, TreeOrDense<ActiveSet>, ...> takes the tree
// path when its step allows it (no constraint writes rows, no two joints share a variable) and
// Dense otherwise; Retargeter<ErrorMap, ActiveSet, ...> always solves the dense problem. The two
// paths reach the same solution up to round-off (the tree solver is exact, as ActiveSet is).

#include <concepts>
#include <cstdint>

#include "retarget/qp/backend.hpp"
#include "retarget/qp/problem.hpp"
#include "retarget/qp/tree_active_set.hpp"
#include "retarget/qp/tree_problem.hpp"

namespace retarget {

/// Which problem a step's QP was solved as.
enum class QpPath : std::uint8_t { Dense, Tree };

inline const char* toString(QpPath path) {
  return path == QpPath::Tree ? "tree" : "dense";
}

/// A backend that can also solve the per-body form of a bounds-only problem.
template <class B>
concept TreeQpBackend = QpBackend<B> &&
    requires(B backend, const TreeQpProblem& tree, QpSolution& solution) {
  backend.reserve(tree);
  { backend.solve(tree, solution) }
  noexcept->std::same_as<QpStatus>;
};

template <QpBackend Dense>
class TreeOrDense {
  static_assert(Dense::enforcesInequalities,
                "TreeOrDense pairs the exact tree solver with an exact dense backend");

 public:
  static constexpr bool enforcesInequalities = true;

  void reserve(int variables, int inequalities, int equalities) {
    dense_.reserve(variables, inequalities, equalities);
  }
  QpStatus solve(const QpProblem& problem, QpSolution& solution) noexcept {
    return dense_.solve(problem, solution);
  }
  /// Takes the tree problem's structure (allocates; throws Error when it is not a tree).
  void reserve(const TreeQpProblem& structure) { tree_.reserve(structure); }
  QpStatus solve(const TreeQpProblem& problem, QpSolution& solution) noexcept {
    return tree_.solve(problem, solution);
  }

  /// The two solvers, for their settings (ActiveSet::options, TreeActiveSet::options).
  Dense& dense() { return dense_; }
  const Dense& dense() const { return dense_; }
  TreeActiveSet& tree() { return tree_; }
  const TreeActiveSet& tree() const { return tree_; }

 private:
  Dense dense_;
  TreeActiveSet tree_;
};

}  // namespace retarget
