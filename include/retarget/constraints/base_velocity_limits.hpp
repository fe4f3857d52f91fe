#pragma once
// BaseVelocityLimits: caps each component of the floating base's world-aligned linear and
// angular velocity, |v_B,k| ≤ linear, |ω_B,k| ≤ angular (a box, not a ball, so that it stays a
// set of bounds). No effect on a fixed base.

#include <cmath>
#include <string>

#include "retarget/constraints/constraint.hpp"
#include "retarget/core/error.hpp"
#include "retarget/lie/so3.hpp"

namespace retarget {

class BaseVelocityLimits {
 public:
  static constexpr bool needsRows = false;
  static constexpr bool readsBodyPositions = false;  // joint coordinates and ν only

  /// Defaults: 3 m/s and 2π rad/s per component, well above a person's pelvis.
  explicit BaseVelocityLimits(const Model& model, double linear = 3.0, double angular = 2.0 * kPi)
      : linear_(linear), angular_(angular), floating_(model.floatingBase()) {
    if (!(linear > 0.0) || !(angular > 0.0))
      throw Error("BaseVelocityLimits: limits must be > 0, got linear " + std::to_string(linear) +
                  ", angular " + std::to_string(angular));
  }

  double linear() const { return linear_; }
  double angular() const { return angular_; }

  int rows() const { return 0; }

  void apply(const ConstraintContext&, QpProblem& p, int /*firstRow*/) noexcept {
    if (!floating_) return;
    for (int k = 0; k < 3; ++k) tightenBounds(p, k, -linear_, linear_);
    for (int k = 3; k < 6; ++k) tightenBounds(p, k, -angular_, angular_);
  }

 private:
  double linear_, angular_;
  bool floating_;
};
static_assert(RetargetingConstraint<BaseVelocityLimits>);

}  // namespace retarget
