#pragma once
// Recovery from discontinuities while streaming (docs/retargeting.md, "Recovery from jumps"). A
// stream whose segments turn further between two ticks than any person turns (a suit's
// dropout released, a sender restarted from another posture, a recording replayed from its
// start) leaves the stepped robot in the basin it was in: bound by its velocity limits, each
// step only approaches the new targets, and the nearest optimum is often a wrong one. The
// offline loop solves such a frame afresh and lets the output jump (offline/jump_recovery.hpp);
// a robot cannot jump. StreamRecovery ticks a Retargeter in the host's place and, on a jump:
//  1. solves the frame afresh on a shadow retargeter made at set-up (Retargeter::restart: the
//     neutral posture, the heading re-aligned);
//  2. if that posture's error potential, judged under the streamed retargeter's own targets, is
//     below `gain` times the stepped one's, moves the output to it along a straight line in
//     joint space (the base with it), as fast as the slowest joint's velocity limit allows:
//     every joint within its limit on every tick, and the posture reached after
//     ceil(max_i |Δs_i| / (v_i dt)) ticks at most (the bound `recoveryTicks()` gives on the
//     jump's tick); the retargeter then steps on from there;
//  3. reports it: jumped() on the tick of the jump, recovering() while it moves.
// While it moves, the output follows that line, not the person: the fresh posture is of the
// jump's frame. The move is kinematic (Retargeter::setConfiguration): a retargeter with contact
// constraints is not held to them on those ticks, and its velocity() reads 0.
//
// The tick allocates nothing and throws nothing; the fresh solve iterates up to the options'
// initialisation iterations (a few hundred steps) on the jump's tick only. A host that knows
// better (a new take, a new person) calls Retargeter::restart itself.

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include "retarget/constraints/joint_velocity_limits.hpp"
#include "retarget/lie/so3.hpp"
#include "retarget/retargeting/human_frame.hpp"
#include "retarget/retargeting/status.hpp"

namespace retarget {

struct StreamRecoveryOptions {
  double jumpAngle = 60.0 * kPi / 180;      // rad between ticks, any mapped segment
  double baseJumpAngle = 20.0 * kPi / 180;  // rad between ticks, the map's heading segment
  double gain = 0.8;  // the fresh posture is taken below gain × the stepped error potential
};

/// Σ w_i θ_i² / 2 over the mapped links at a retargeter's current posture: what a posture
/// solved afresh is judged by against the stepped one (here and in offline/jump_recovery.hpp).
template <class R>
double errorPotential(R& rt) {
  const Eigen::VectorXd& theta = rt.trackingErrors();
  double sum = 0;
  for (int i = 0; i < theta.size(); ++i) sum += 0.5 * rt.linkWeight(i) * theta[i] * theta[i];
  return sum;
}

template <class R>
class StreamRecovery {
 public:
  /// Sized from `rt` (its model, map and constraints, copied into the shadow), after
  /// rt.initialize(): the first tick compares its targets with the ones rt holds now. Set-up:
  /// may allocate and throw.
  explicit StreamRecovery(const R& rt, StreamRecoveryOptions options = {})
      : options_(options),
        shadow_(rt),
        previous_(std::size_t(rt.linkCount())),
        goalJoints_(rt.jointPositions()),
        startJoints_(rt.jointPositions()),
        joints_(rt.jointPositions()),
        savedJoints_(rt.jointPositions()),
        limits_(velocityLimits(rt)) {
    baseLink_ = rt.linkMap().headingLink;
    for (int i = 0; i < rt.linkCount(); ++i) previous_[std::size_t(i)] = rt.targetOrientation(i);
  }

  /// setTargets(frame) and step(dt) on `rt`, the same retargeter the recovery was made from,
  /// with the recovery above; returns the step's status (Ok on the ticks of a move).
  Status tick(R& rt, const HumanFrame& frame, double dt) noexcept {
    jumped_ = false;
    const Status targets = rt.setTargets(frame);
    const bool jump = targets == Status::Ok && isJump(rt);
    remember(rt);
    if (recovering_) return move(rt, dt);
    const Status status = rt.step(dt);
    if (jump) {
      jumped_ = true;
      ++jumps_;
      if (solveAfresh(rt, frame)) {
        ++recoveries_;
        recovering_ = true;
        startBase_ = rt.basePose();
        startJoints_ = rt.jointPositions();
        progress_ = 0.0;
        recoveryTicks_ = ticksToGoal(dt);
      }
    }
    return status;
  }

  bool jumped() const { return jumped_; }          // on the last tick
  bool recovering() const { return recovering_; }  // moving to a fresh posture
  long jumps() const { return jumps_; }
  long recoveries() const { return recoveries_; }
  /// Ticks the last recovery takes at most, as bounded on its jump's tick (at that tick's dt).
  long recoveryTicks() const { return recoveryTicks_; }
  /// The fresh posture of the last recovery.
  const Pose& goalBase() const { return goalBase_; }
  const Eigen::VectorXd& goalJoints() const { return goalJoints_; }

 private:
  static Eigen::VectorXd velocityLimits(const R& rt) {
    if constexpr (requires { rt.template constraint<JointVelocityLimits>().limits(); }) {
      return rt.template constraint<JointVelocityLimits>().limits();
    } else {
      const Model& model = rt.model();
      Eigen::VectorXd v(model.variableCount());
      for (int i = 0; i < model.variableCount(); ++i) v[i] = model.variable(i).limits.velocity;
      return v;
    }
  }

  /// Whether a link's target turned further than its threshold since the last tick (the
  /// targets are the segments' orientations turned by constants: the same angles).
  bool isJump(const R& rt) const {
    for (int i = 0; i < rt.linkCount(); ++i) {
      const Matrix3 turn = previous_[std::size_t(i)].transpose() * rt.targetOrientation(i);
      const double angle = std::acos(std::clamp((turn.trace() - 1.0) / 2.0, -1.0, 1.0));
      if (angle > (i == baseLink_ ? options_.baseJumpAngle : options_.jumpAngle)) return true;
    }
    return false;
  }

  void remember(const R& rt) {
    for (int i = 0; i < rt.linkCount(); ++i) previous_[std::size_t(i)] = rt.targetOrientation(i);
  }

  /// The fresh solve on the shadow; whether its posture is better under rt's own targets.
  bool solveAfresh(R& rt, const HumanFrame& frame) noexcept {
    try {
      const double stepped = errorPotential(rt);
      shadow_.setConfiguration(rt.basePose(), rt.jointPositions());
      if (isFailure(shadow_.restart(frame))) return false;
      goalBase_ = shadow_.basePose();
      goalJoints_ = shadow_.jointPositions();
      savedBase_ = rt.basePose();
      savedJoints_ = rt.jointPositions();
      rt.setConfiguration(goalBase_, goalJoints_);
      const double fresh = errorPotential(rt);
      rt.setConfiguration(savedBase_, savedJoints_);
      return fresh < options_.gain * stepped;
    } catch (...) {  // bad targets: restart refused them; keep streaming as stepped
      return false;
    }
  }

  /// The fraction of the whole line the slowest joint covers in dt (∞: no joint moves).
  double fractionPerTick(double dt) const {
    double fraction = std::numeric_limits<double>::infinity();
    for (int i = 0; i < goalJoints_.size(); ++i) {
      const double distance = std::abs(goalJoints_[i] - startJoints_[i]);
      const double v = limits_[i];
      if (distance > 0 && v > 0 && std::isfinite(v))
        fraction = std::min(fraction, v * dt / distance);
    }
    return fraction;
  }

  long ticksToGoal(double dt) const {
    const double f = fractionPerTick(dt);
    return std::isfinite(f) && f > 0 ? long(std::ceil(1.0 / f - 1e-12)) : 1;
  }

  Status move(R& rt, double dt) noexcept {
    if (!(dt > 0.0) || !std::isfinite(dt)) return Status::InvalidTimeStep;
    progress_ = std::min(1.0, progress_ + fractionPerTick(dt));
    joints_ = startJoints_ + progress_ * (goalJoints_ - startJoints_);
    Pose base;
    base.p = startBase_.p + progress_ * (goalBase_.p - startBase_.p);
    base.R = exp(progress_ * log(goalBase_.R * startBase_.R.transpose())) * startBase_.R;
    try {
      rt.setConfiguration(base, joints_);
    } catch (...) {  // sizes fixed at set-up and values finite: not reached
      recovering_ = false;
      return Status::InvalidTarget;
    }
    if (progress_ >= 1.0) recovering_ = false;
    return Status::Ok;
  }

  StreamRecoveryOptions options_;
  R shadow_;
  std::vector<Matrix3> previous_;  // each link's target at the last tick
  bool jumped_ = false, recovering_ = false;
  int baseLink_ = -1;
  long jumps_ = 0, recoveries_ = 0, recoveryTicks_ = 0;
  double progress_ = 0;
  Pose goalBase_, startBase_, savedBase_;
  Eigen::VectorXd goalJoints_, startJoints_, joints_, savedJoints_, limits_;
};

}  // namespace retarget
