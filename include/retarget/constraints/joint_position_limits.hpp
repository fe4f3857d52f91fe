#pragma once
// JointPositionLimits (design.md §2.4): joint position limits stated as velocity bounds for one
// step, (s_min − s)/dt ≤ ṡ ≤ (s_max − s)/dt, so that s + ṡ dt stays inside the limits. The
// retargeter keeps s inside the limits at all times (it clamps the initial configuration), so
// 0 is always within these bounds and they never conflict with velocity limits. `project`
// removes the round-off of s + ṡ dt (at most an ulp past a limit).

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <string>

#include "retarget/constraints/constraint.hpp"
#include "retarget/core/error.hpp"

namespace retarget {

class JointPositionLimits {
 public:
  static constexpr bool needsRows = false;
  static constexpr bool readsBodyPositions = false;  // joint coordinates and ν only

  /// Limits from the model (continuous joints: none).
  explicit JointPositionLimits(const Model& model)
      : joints_(model), lower_(model.variableCount()), upper_(model.variableCount()) {
    for (int i = 0; i < model.variableCount(); ++i) {
      lower_[i] = model.variable(i).limits.lower;
      upper_[i] = model.variable(i).limits.upper;
    }
    modelLower_ = lower_;
    modelUpper_ = upper_;
  }

  /// Narrows one joint's limits, e.g. to keep clear of a mechanical stop. The model's limits
  /// always hold (the retargeter clamps every output into them): a limit beyond them is taken
  /// as the model's. Throws naming the joint when lower > upper, either is NaN, or the range
  /// lies wholly outside the model's (no posture could satisfy both).
  void setLimits(const std::string& joint, double lower, double upper) {
    const int i = joints_.index(joint, "JointPositionLimits");
    if (!(lower <= upper) || std::isnan(lower) || std::isnan(upper))
      throw Error("JointPositionLimits: joint '" + joint + "': lower limit " +
                  std::to_string(lower) + " is not ≤ upper limit " + std::to_string(upper));
    const double lo = std::max(lower, modelLower_[i]), hi = std::min(upper, modelUpper_[i]);
    if (!(lo <= hi))
      throw Error("JointPositionLimits: joint '" + joint + "': limits [" + std::to_string(lower) +
                  ", " + std::to_string(upper) + "] lie outside the model's [" +
                  std::to_string(modelLower_[i]) + ", " + std::to_string(modelUpper_[i]) + "]");
    lower_[i] = lo;
    upper_[i] = hi;
  }

  const Eigen::VectorXd& lower() const { return lower_; }
  const Eigen::VectorXd& upper() const { return upper_; }

  int rows() const { return 0; }

  void apply(const ConstraintContext& c, QpProblem& p, int /*firstRow*/) noexcept {
    const int offset = c.model.baseDofs();
    const double inverseDt = 1.0 / c.dt;
    for (int i = 0; i < lower_.size(); ++i)
      tightenBounds(p, offset + i, (lower_[i] - c.s[i]) * inverseDt,
                    (upper_[i] - c.s[i]) * inverseDt);
  }

  void project(Eigen::VectorXd& s) const noexcept { s = s.cwiseMax(lower_).cwiseMin(upper_); }

 private:
  JointNames joints_;
  Eigen::VectorXd lower_, upper_;
  Eigen::VectorXd modelLower_, modelUpper_;
};
static_assert(RetargetingConstraint<JointPositionLimits>);

}  // namespace retarget
