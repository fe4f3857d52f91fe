#pragma once
// JointVelocityLimits: |ṡ_i| ≤ v_i. From the URDF's velocity limits, overridable per joint; a
// joint without a limit (URDF velocity 0 or absent) gets `defaultLimit`. This constraint belongs
// in every retargeter (design.md §5): with orientation-only targets the exact QP solution can
// command hundreds of rad/s near singular postures.

#include <Eigen/Core>
#include <cmath>
#include <string>

#include "retarget/constraints/constraint.hpp"
#include "retarget/core/error.hpp"
#include "retarget/lie/so3.hpp"

namespace retarget {

class JointVelocityLimits {
 public:
  static constexpr bool needsRows = false;
  static constexpr bool readsBodyPositions = false;  // joint coordinates and ν only
  /// For joints whose model gives no velocity limit: 4π rad/s (or m/s), beyond human speed.
  static constexpr double kDefaultLimit = 4.0 * kPi;

  explicit JointVelocityLimits(const Model& model, double defaultLimit = kDefaultLimit)
      : joints_(model), limit_(model.variableCount()) {
    checkLimit("default", defaultLimit);
    for (int i = 0; i < model.variableCount(); ++i) {
      const double v = model.variable(i).limits.velocity;
      limit_[i] = std::isfinite(v) && v > 0.0 ? v : defaultLimit;
    }
  }

  void setLimit(const std::string& joint, double limit) {
    checkLimit("joint '" + joint + "'", limit);
    limit_[joints_.index(joint, "JointVelocityLimits")] = limit;
  }
  /// The same limit for every joint.
  void setAll(double limit) {
    checkLimit("all joints", limit);
    limit_.setConstant(limit);
  }

  const Eigen::VectorXd& limits() const { return limit_; }

  int rows() const { return 0; }

  void apply(const ConstraintContext& c, QpProblem& p, int /*firstRow*/) noexcept {
    const int offset = c.model.baseDofs();
    for (int i = 0; i < limit_.size(); ++i) tightenBounds(p, offset + i, -limit_[i], limit_[i]);
  }

 private:
  static void checkLimit(const std::string& what, double limit) {
    if (!(limit > 0.0) || std::isnan(limit))
      throw Error("JointVelocityLimits: " + what + ": a velocity limit must be > 0, got " +
                  std::to_string(limit));
  }

  JointNames joints_;
  Eigen::VectorXd limit_;
};
static_assert(RetargetingConstraint<JointVelocityLimits>);

}  // namespace retarget
