#pragma once
// LinearJointCoupling: user rows on joint positions, A s ≤ b (iCub's shoulder, whose three
// joints are driven by tendons, is the classic case: design.md §5). Stated for the step as
// A (s + ṡ dt) ≤ b, i.e. A ṡ ≤ (b − A s)/dt, so the integrated posture satisfies the rows.
// When the current posture already violates a row (a posture set by hand), the QP may be
// infeasible; the ActiveSet backend then returns the bounds-only optimum and the retargeter
// reports Status::ConstraintsInfeasible.

#include <Eigen/Core>
#include <cmath>
#include <string>
#include <utility>
#include <vector>

#include "retarget/constraints/constraint.hpp"
#include "retarget/core/error.hpp"

namespace retarget {

class LinearJointCoupling {
 public:
  static constexpr bool needsRows = true;
  static constexpr bool readsBodyPositions = false;  // joint coordinates and ν only

  explicit LinearJointCoupling(const Model& model) : joints_(model) {}

  /// Adds the row Σ coefficient · s[joint] ≤ bound. Joints are named as in the URDF.
  void addRow(const std::vector<std::pair<std::string, double>>& terms, double bound) {
    if (!std::isfinite(bound))
      throw Error("LinearJointCoupling: row " + std::to_string(rows()) + ": bound must be finite");
    Eigen::RowVectorXd row = Eigen::RowVectorXd::Zero(joints_.size());
    for (const auto& [joint, coefficient] : terms) {
      if (!std::isfinite(coefficient))
        throw Error("LinearJointCoupling: row " + std::to_string(rows()) + ", joint '" + joint +
                    "': coefficient must be finite");
      row[joints_.index(joint, "LinearJointCoupling")] += coefficient;
    }
    A_.conservativeResize(A_.rows() + 1, joints_.size());
    A_.row(A_.rows() - 1) = row;
    b_.conservativeResize(b_.size() + 1);
    b_[b_.size() - 1] = bound;
  }

  const Eigen::MatrixXd& A() const { return A_; }
  const Eigen::VectorXd& b() const { return b_; }

  int rows() const { return static_cast<int>(A_.rows()); }

  void apply(const ConstraintContext& c, QpProblem& p, int firstRow) noexcept {
    const int offset = c.model.baseDofs(), n = c.model.variableCount();
    const double inverseDt = 1.0 / c.dt;
    for (int r = 0; r < A_.rows(); ++r) {
      p.A.row(firstRow + r).segment(offset, n) = A_.row(r);
      p.b[firstRow + r] = (b_[r] - A_.row(r).dot(c.s)) * inverseDt;
    }
  }

 private:
  JointNames joints_;
  Eigen::MatrixXd A_;
  Eigen::VectorXd b_;
};
static_assert(RetargetingConstraint<LinearJointCoupling>);

}  // namespace retarget
