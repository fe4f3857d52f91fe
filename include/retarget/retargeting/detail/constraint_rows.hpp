#pragma once
// The constraints' part of a Retargeter step: each constraint's block of rows in the QP, the
// bounds and rows written afresh every step, and the fallback when the rows cannot all hold.
// noexcept and allocation-free after setUp.

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <limits>
#include <tuple>
#include <type_traits>

#include "retarget/constraints/constraint.hpp"
#include "retarget/qp/backend.hpp"
#include "retarget/qp/problem.hpp"

namespace retarget::detail {

template <RetargetingConstraint... Constraints>
class ConstraintRows {
 public:
  static constexpr int kCount = static_cast<int>(sizeof...(Constraints));
  static_assert(kCount <= 32, "at most 32 constraint types (relaxedConstraints bits)");
  /// Whether any constraint type can write rows (else the QP has bounds only).
  static constexpr bool kMayWriteRows =
      ((Constraints::needsRows || WritesEqualityRows<Constraints>) || ...);

  /// Lays the constraints' rows out in order over nv variables, and sizes the rows' backup; the
  /// problem is then sized from rows() and equalities().
  void setUp(const std::tuple<Constraints...>& constraints, int nv) {
    int k = 0;
    rows_ = equalities_ = 0;
    std::apply(
        [&](const auto&... c) {
          ((blocks_[k++] = {rows_, c.rows(), equalities_, equalityRowsOf(c)}, rows_ += c.rows(),
            equalities_ += equalityRowsOf(c)),
           ...);
        },
        constraints);
    backup_.A.setZero(rows_, nv);
    backup_.C.setZero(equalities_, nv);
    backup_.b.setZero(rows_);
    backup_.d.setZero(equalities_);
  }

  /// Whether every constraint still writes the rows laid out by setUp (a foot added later would
  /// write beyond the problem's rows).
  bool layoutHolds(const std::tuple<Constraints...>& constraints) const noexcept {
    int k = 0;
    bool holds = true;
    std::apply(
        [&](const auto&... c) {
          ((holds = holds && blocks_[k].count == c.rows() &&
                    blocks_[k].equalityCount == equalityRowsOf(c),
            ++k),
           ...);
        },
        constraints);
    return holds;
  }

  int rows() const { return rows_; }
  int equalities() const { return equalities_; }

  /// The bounds reset to ±∞, then each constraint's bounds and rows. `idleBase`: a floating
  /// base's linear velocity has no cost term but its regulariser (no base position target), so
  /// that with no rows its optimum is 0 (see below).
  void apply(std::tuple<Constraints...>& constraints, const ConstraintContext& context,
             QpProblem& problem, bool idleBase) noexcept {
    problem.lower.setConstant(-std::numeric_limits<double>::infinity());
    problem.upper.setConstant(std::numeric_limits<double>::infinity());
    int k = 0;
    const auto applyOne = [&](auto& c) {
      const RowBlock& block = blocks_[k++];
      if constexpr (WritesEqualityRows<std::remove_cvref_t<decltype(c)>>)
        c.apply(context, problem, block.first, block.equalityFirst);
      else
        c.apply(context, problem, block.first);
    };
    std::apply([&](auto&... c) { (applyOne(c), ...); }, constraints);
    // The base's linear velocity with no base position target and no rows (which could involve
    // it): its block of H is λ_B I, coupled to nothing, with g = 0 there, so its optimum is 0.
    // Fixed at 0 it leaves the QP's free set: three columns fewer to factor and solve for, the
    // same solution.
    if constexpr (!kMayWriteRows)
      if (idleBase)
        for (int i = 0; i < 3; ++i)
          if (problem.lower[i] <= 0.0 && problem.upper[i] >= 0.0) {
            problem.lower[i] = 0.0;
            problem.upper[i] = 0.0;
          }
  }

  /// Rows that cannot all hold (or an iteration limit: cycling at a degenerate vertex of the
  /// rows): the constraints are taken back in priority order, the first in Constraints...
  /// first, each in the strongest form that stays feasible with the ones before it: obeyed;
  /// else held — its equality rows at zero velocity, its rows that ask for motion (b < 0: get
  /// back inside at some speed) at "no further out" (b = 0), which ν = 0 satisfies; else
  /// dropped. A stance foot whose drift correction the joint limits cannot follow thus stays
  /// where it is instead of sliding, and a CoM that cannot be brought back over the feet goes
  /// no further out, while a later row that contradicts an earlier one gives way to it. The
  /// bounds (joint limits) are never relaxed; apply() writes every row afresh next step.
  /// Returns the constraints held or dropped (bit k: the k-th of Constraints...) and leaves
  /// the solution of the final problem in `solution` and its status in `status`.
  template <class Backend>
  std::uint32_t relax(Backend& backend, QpProblem& problem, QpSolution& solution,
                      QpStatus& status) noexcept {
    const auto unsolved = [&] {
      return status == QpStatus::Infeasible || status == QpStatus::IterationLimit;
    };
    backup_.A = problem.A;  // sized at set-up: no allocation
    backup_.b = problem.b;
    backup_.C = problem.C;
    backup_.d = problem.d;
    problem.A.setZero();
    problem.b.setZero();
    problem.C.setZero();
    problem.d.setZero();
    std::uint32_t relaxed = 0;
    bool solved = false;
    for (int c = 0; c < kCount; ++c) {
      const RowBlock& k = blocks_[c];
      if (k.count == 0 && k.equalityCount == 0) continue;
      auto A = problem.A.middleRows(k.first, k.count);
      auto b = problem.b.segment(k.first, k.count);
      auto C = problem.C.middleRows(k.equalityFirst, k.equalityCount);
      auto d = problem.d.segment(k.equalityFirst, k.equalityCount);
      A = backup_.A.middleRows(k.first, k.count);  // obeyed
      b = backup_.b.segment(k.first, k.count);
      C = backup_.C.middleRows(k.equalityFirst, k.equalityCount);
      d = backup_.d.segment(k.equalityFirst, k.equalityCount);
      status = backend.solve(problem, solution);
      if (!unsolved()) {
        solved = true;
        continue;
      }
      relaxed |= 1u << c;
      if (!d.isZero(0.0) || (b.array() < 0.0).any()) {  // held
        d.setZero();
        b = b.cwiseMax(0.0);
        status = backend.solve(problem, solution);
        if (!unsolved()) {
          solved = true;
          continue;
        }
      }
      A.setZero();  // dropped
      b.setZero();
      C.setZero();
      d.setZero();
      solved = false;
    }
    if (!solved) status = backend.solve(problem, solution);
    return relaxed;
  }

  /// Tells each constraint that has `rowsRelaxed()` (constraint.hpp) and whose bit is set in
  /// `relaxed` that its rows were held or dropped in this step.
  static void notifyRelaxed(std::tuple<Constraints...>& constraints,
                            std::uint32_t relaxed) noexcept {
    if (relaxed == 0) return;
    int k = 0;
    const auto notifyOne = [&](auto& c) {
      if constexpr (requires { c.rowsRelaxed(); })
        if (relaxed & (1u << k)) c.rowsRelaxed();
      ++k;
    };
    std::apply([&](auto&... c) { (notifyOne(c), ...); }, constraints);
  }

 private:
  struct RowBlock {
    int first = 0, count = 0;                  // inequality rows of A
    int equalityFirst = 0, equalityCount = 0;  // equality rows of C
  };
  std::array<RowBlock, kCount> blocks_{};
  int rows_ = 0, equalities_ = 0;
  struct {
    Eigen::MatrixXd A, C;
    Eigen::VectorXd b, d;
  } backup_;  // the rows as the constraints wrote them, while relax() works
};

}  // namespace retarget::detail
