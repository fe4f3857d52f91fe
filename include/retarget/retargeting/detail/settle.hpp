#pragma once
// Settling a Retargeter on its current targets (Retargeter::settle): the step iterated on the
// targets held still (no feed-forward) until the posture stops moving, each step shortened
// until the error's potential does not rise. An algorithm over the retargeter's state whose
// parameters come in a struct; nothing of it stays behind in the state but the posture.

#include <algorithm>

#include "retarget/lie/rotation_error.hpp"
#include "retarget/retargeting/detail/initialize.hpp"
#include "retarget/retargeting/detail/retargeter_core.hpp"

namespace retarget::detail {

struct SettleParameters {
  int iterations = 1000;    // at most
  double tolerance = 1e-9;  // until max |Δs| (rad or m) falls below this

  static SettleParameters from(const RetargeterOptions& o) {
    return {o.settleIterations, o.settleTolerance};
  }
};

/// Σ w_i K_i P(R*_i, R_i) (+ ½ w K ‖p* − p‖² with base position tracking) at the current
/// posture, K the gains of a step over dt: the function whose stationary points are the step's
/// fixed points, Σ w_i K_i J_iᵀ E_i = 0 (lie/rotation_error.hpp); 0 for an error map without a
/// potential.
template <RotationError ErrorMap, class Core>
double potential(Core& core, double dt) noexcept {
  if constexpr (RotationErrorWithPotential<ErrorMap>) {
    forwardKinematics<KinematicsScope::Rotations>(core.model, core.data, core.out.base,
                                                  core.out.joints);
    const double maxGain = 1.0 / dt;
    double sum = 0.0;
    for (int i = 0; i < core.targets.linkCount(); ++i) {
      const ResolvedLink& link = core.targets.link(i);
      if (link.weight != 0.0)
        sum += link.weight * std::min(link.gain, maxGain) *
               ErrorMap::potential(core.targets.target(i), core.bodyOrientation(i));
    }
    const BasePositionTracking& bp = core.options.basePosition;
    if (bp.enabled && core.targets.haveBasePositionTarget())
      sum += 0.5 * bp.weight * std::min(bp.gain, maxGain) *
             (core.targets.basePositionTarget() - core.out.base.p).squaredNorm();
    return sum;
  } else {
    return 0.0;
  }
}

/// `settled` and `step`: workspaces sized nv and the joint count (no allocation here).
template <RotationError ErrorMap, class Core>
IterationResult settle(Core& core, double dt, const SettleParameters& p, Eigen::VectorXd& settled,
                       Eigen::VectorXd& step) noexcept {
  if (!(dt > 0.0) || !std::isfinite(dt)) return {core.hold(Status::InvalidTimeStep), 0};
  if (!core.targets.allValid()) return {core.hold(Status::InvalidTarget), 0};
  settled = core.out.velocity;  // the step before
  // Targets held still: ω* would push past them every iteration.
  const StepShaping shaping{0.0};
  IterationResult result;
  Eigen::VectorXd& s = core.out.joints;
  Pose& base = core.out.base;
  double merit = potential<ErrorMap>(core, dt);
  while (result.iterations < p.iterations) {
    core.previous = s;
    const Pose start = base;
    const Status status = core.advance(dt, shaping);
    ++result.iterations;
    if (status != Status::Ok) result.status = status;
    if (isFailure(status)) break;
    double change = core.movedSince(core.previous, start);
    double scale = 1.0;
    if constexpr (RotationErrorWithPotential<ErrorMap>) {
      step = s - core.previous;
      const Vector3 dp = base.p - start.p, dr = log(base.R * start.R.transpose());
      double next = potential<ErrorMap>(core, dt);
      const double slack = 1e-15 * (1.0 + merit);  // round-off of the sum
      for (int halvings = 0; next > merit + slack && halvings < 10; ++halvings) {
        scale *= 0.5;
        s = core.previous + scale * step;  // between two postures within the limits
        if (core.model.floatingBase()) base = Pose{exp(scale * dr) * start.R, start.p + scale * dp};
        next = potential<ErrorMap>(core, dt);
      }
      if (next > merit + slack) {  // no step along the direction lowers it: stationary
        s = core.previous;
        base = start;
        break;
      }
      // A full step that lowers it by no more than round-off: stationary too (in a flat
      // valley, the step can wander at 1e-8 rad for ever with the sum unchanged to 12 digits).
      if (scale == 1.0 && merit - next <= 1e-15 * (1.0 + merit)) change = 0.0;
      merit = next;
    }
    settled += scale * core.out.velocity;
    if (!(change > p.tolerance)) break;
  }
  core.out.velocity = settled;
  core.out.status = result.status;
  return result;
}

}  // namespace retarget::detail
