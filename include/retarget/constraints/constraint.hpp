#pragma once
// What a retargeting constraint is (design.md §2.4, G(s) ν ≤ g(s)): a small policy that, once per
// tick, tightens the QP's variable bounds and fills its own block of general rows. The
// retargeter owns one instance of each constraint type it is given, resets the bounds to ±∞,
// then lets each constraint apply itself in order; bounds therefore intersect.
//
// A constraint type C provides
//   - `static constexpr bool needsRows`: whether it writes general rows A ν ≤ b (a backend that
//     ignores rows then fails to compile with it);
//   - `int rows() const`: how many rows it writes, fixed once constructed (the QP is sized from
//     it);
//   - `void apply(const ConstraintContext&, QpProblem&, int firstRow) noexcept`: tighten
//     lower/upper and fill rows [firstRow, firstRow + rows()) of A and b; no allocation;
//   - optionally equality rows C ν = d as well: `int equalityRows() const` (fixed once
//     constructed) and `void apply(const ConstraintContext&, QpProblem&, int firstRow,
//     int firstEqualityRow) noexcept` instead of the three-argument form, filling rows
//     [firstEqualityRow, firstEqualityRow + equalityRows()) of C and d too; an unused equality
//     row is left 0·ν = 0 (the solver skips it). An equality the active set holds from the
//     start costs less than the pair of inequalities ν ≤ y, −ν ≤ −y it replaces, which the
//     dual iterations rediscover every tick and which is degenerate (both sides active);
//   - optionally `void project(Eigen::VectorXd& s) const noexcept`, called on the joint
//     coordinates after integration (position limits use it to remove the last ulp of
//     round-off, so that outputs never leave the limits);
//   - optionally `void rowsRelaxed() noexcept`, called after a step whose QP could not hold
//     this constraint's rows and held or dropped them (constraint_rows.hpp), so that a
//     constraint that predicts from its rows' effect (FootContact) does not take what the
//     step did for what its rows asked;
//   - optionally `static constexpr bool readsBodyPositions = false` for a constraint that reads
//     no body position from the context's Data (joint or base velocities only): when every
//     constraint says so, the retargeter's forward kinematics skips the positions.

#include <Eigen/Core>
#include <algorithm>
#include <concepts>
#include <string>
#include <utility>
#include <vector>

#include "retarget/core/error.hpp"
#include "retarget/model/data.hpp"
#include "retarget/qp/problem.hpp"

namespace retarget {

/// The state a constraint sees: the robot at the start of the step and the step length.
struct ConstraintContext {
  const Model& model;
  // Forward kinematics at (base, s) done. Writable so that a constraint can derive quantities
  // of its own into the shared workspace (CenterOfMassSupport: data.com, subtreeMoment); the
  // poses and axes themselves must not be changed.
  Data& data;
  const Pose& base;          // world pose of the base
  const Eigen::VectorXd& s;  // joint coordinates (model.variableCount())
  double dt;                 // > 0, finite
};

/// A constraint that writes equality rows too (see above).
template <class C>
concept WritesEqualityRows = requires(C& c, const C& cc, const ConstraintContext& context,
                                      QpProblem& problem, int row) {
  { cc.equalityRows() } -> std::convertible_to<int>;
  { c.apply(context, problem, row, row) }
  noexcept;
};

template <class C>
concept RetargetingConstraint = requires(C& c, const C& cc, const ConstraintContext& context,
                                         QpProblem& problem, int row) {
  { C::needsRows } -> std::convertible_to<bool>;
  { cc.rows() } -> std::convertible_to<int>;
}
&&(WritesEqualityRows<C> ||
   requires(C & c, const ConstraintContext& context, QpProblem& problem, int row) {
     { c.apply(context, problem, row) }
     noexcept;
   });

/// Equality rows of a constraint (0 for one that writes inequalities only).
template <class C>
int equalityRowsOf(const C& c) noexcept {
  if constexpr (WritesEqualityRows<C>)
    return c.equalityRows();
  else
    return 0;
}

/// Names of a model's joints or links, kept by constraints so that their set-up functions can
/// take names without holding on to the model (a retargeter owns a copy of it, and moves).
class ModelNames {
 public:
  int size() const { return static_cast<int>(names_.size()); }
  /// Index of a name; throws naming the constraint and the name when there is none.
  int index(const std::string& name, const char* constraint) const {
    for (int i = 0; i < size(); ++i)
      if (names_[i] == name) return i;
    throw Error(std::string(constraint) + ": robot '" + robot_ + "' has no " + what_ + " '" + name +
                "'");
  }

 protected:
  ModelNames(std::string robot, const char* what) : robot_(std::move(robot)), what_(what) {}
  std::vector<std::string> names_;

 private:
  std::string robot_;
  const char* what_;
};

/// The independent coordinates (model.variables()).
struct JointNames : ModelNames {
  explicit JointNames(const Model& model) : ModelNames(model.name(), "independent joint") {
    for (const Variable& v : model.variables()) names_.push_back(v.name);
  }
};

/// The links (model.frames()).
struct FrameNames : ModelNames {
  explicit FrameNames(const Model& model) : ModelNames(model.name(), "link") {
    for (const Frame& f : model.frames()) names_.push_back(f.name);
  }
};

/// Whether constraint C reads the bodies' world positions from the context's Data (a foot's
/// sole, the centre of mass). A constraint that does not declares
/// `static constexpr bool readsBodyPositions = false`, and a Retargeter whose constraints all do
/// so skips them in its forward kinematics; undeclared, they are computed.
template <class C>
constexpr bool readsBodyPositions() {
  if constexpr (requires { C::readsBodyPositions; })
    return C::readsBodyPositions;
  else
    return true;
}

/// Tightens bound i of the problem to [lower, upper] ∩ its current bounds.
/// (std::max and std::min, not branches: the constraints' loops then vectorise; a NaN argument
/// leaves the bound as it was, as a comparison would.)
inline void tightenBounds(QpProblem& problem, int i, double lower, double upper) noexcept {
  problem.lower[i] = std::max(problem.lower[i], lower);
  problem.upper[i] = std::min(problem.upper[i], upper);
}

}  // namespace retarget
