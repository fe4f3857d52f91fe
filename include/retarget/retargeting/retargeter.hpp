#pragma once
// Retargeter<ErrorMap, Backend, Constraints...>: the dynamical inverse kinematics of
// docs/design.md, one QP per tick.
//
// Per mapped link i, with desired orientation R*_i = I_R_Hi · Hi_R_Ri and desired angular
// velocity ω*_i = I_ω_Hi, the step solves
//
//   ν = argmin Σ_i w_i ‖J_i ν − y_i‖² + ‖Λ ν‖²   subject to the constraints' bounds and rows,
//   y_i = K_i E_i + c ω*_i,   E_i = ErrorMap::error(R*_i, R_i(q)),
//
// i.e. the law V_i + K_i E_i = 0 in least squares, then integrates ν over dt. How the target's
// own motion enters (the coefficient c) depends on when the targets hold:
//  - TargetTiming::EndOfStep (default): the targets set before step(dt) are where the robot
//    should be at the end of the step (the newest suit sample). The error at the start of the
//    step is E_i − ω*_i dt, so y_i = K_i E_i + (1 − K_i dt) ω*_i. With the default deadbeat gain
//    K_i = 1/dt this is y_i = E_i / dt: the step lands on the target, to first order, and the
//    feed-forward is exact over the interval (an order of magnitude more accurate than the
//    textbook form at the same cost: docs/retargeting.md).
//  - TargetTiming::StartOfStep: the textbook form, E and ω* both at the start, explicit Euler:
//    y_i = K_i E_i + ω*_i.
// K_i is capped at 1/dt (beyond that a step would overshoot). ν = (v_B, ω_B, ṡ) for a floating
// base, ṡ for a fixed one. Integration: s ← s + ṡ dt, p_B ← p_B + v_B dt,
// R_B ← exp([ω_B]× dt) R_B.
//
// The pieces: target intake, cost assembly, the constraints' rows and their fallback, and the
// step's mechanics in retargeting/detail/; initialize() and settle() are algorithms over that
// state (detail/initialize.hpp, detail/settle.hpp). Backend is a policy: TreeOrDense<ActiveSet>
// (the default) solves bounds-only steps on the kinematic tree, ActiveSet always densely.
//
// The tick (setTarget, setTargets, step, tick, trackingErrors) is noexcept and allocates
// nothing. Bad input is rejected with a status and the output held: dt not finite or ≤ 0,
// targets that are not finite rotations. Outputs never contain NaN and never leave the model's
// joint limits.

#include <Eigen/Core>
#include <concepts>
#include <cstdint>
#include <string>
#include <tuple>
#include <utility>

#include "retarget/constraints/constraint.hpp"
#include "retarget/constraints/joint_position_limits.hpp"
#include "retarget/constraints/joint_velocity_limits.hpp"
#include "retarget/core/error.hpp"
#include "retarget/lie/rotation_error.hpp"
#include "retarget/qp/active_set.hpp"
#include "retarget/qp/backend.hpp"
#include "retarget/qp/tree_or_dense.hpp"
#include "retarget/retargeting/detail/initialize.hpp"
#include "retarget/retargeting/detail/retargeter_core.hpp"
#include "retarget/retargeting/detail/settle.hpp"
#include "retarget/retargeting/human_frame.hpp"
#include "retarget/retargeting/link_map.hpp"
#include "retarget/retargeting/options.hpp"
#include "retarget/retargeting/status.hpp"
#include "retarget/retargeting/tick.hpp"

namespace retarget {

template <RotationError ErrorMap = LogMap, QpBackend Backend = TreeOrDense<ActiveSet>,
          RetargetingConstraint... Constraints>
class Retargeter {
  static_assert(Backend::enforcesInequalities ||
                    !((Constraints::needsRows || WritesEqualityRows<Constraints>) || ...),
                "this QP backend ignores general rows (A x <= b), and a constraint of this "
                "Retargeter needs them: use the ActiveSet backend or drop that constraint");
  using Core = detail::RetargeterCore<ErrorMap, Backend, Constraints...>;

 public:
  using Options = RetargeterOptions;

  /// Builds every constraint from the model (each constraint type must be constructible from
  /// `const Model&`). Throws retarget::Error naming the map entry or option at fault.
  Retargeter(Model model, LinkMap map,
             Options options = {}) requires(std::constructible_from<Constraints, const Model&>&&...)
      : core_(std::move(model), std::move(map), options) {
    sizeWorkspaces();
  }

  /// Takes configured constraint instances (e.g. a LinearJointCoupling with its rows). Their
  /// rows are laid out here: configure them (feet, couplings) before, not through constraint().
  Retargeter(Model model, LinkMap map, Options options, Constraints... constraints)
      : core_(std::move(model), std::move(map), options, std::move(constraints)...) {
    sizeWorkspaces();
  }

  // ------------------------------------------------------------------ set-up (may throw)

  /// Sets the robot's posture; joints are clamped into their limits. Throws on a wrong size or
  /// non-finite values.
  void setConfiguration(const Pose& base, const Eigen::VectorXd& s) {
    const Model& model = core_.model;
    if (s.size() != model.variableCount())
      throw Error("Retargeter::setConfiguration: robot '" + model.name() + "' has " +
                  std::to_string(model.variableCount()) + " joint coordinates, got " +
                  std::to_string(s.size()));
    if (!s.allFinite() || !base.p.allFinite() || !base.R.allFinite())
      throw Error("Retargeter::setConfiguration: non-finite configuration");
    core_.out.base = model.floatingBase() ? Pose{orthonormalize(base.R), base.p} : base;
    core_.out.joints = s;
    core_.keepWithinLimits();
    core_.out.velocity.setZero();
  }

  /// Starts streaming on the right posture ("a good first frame", docs/retargeting.md): sets
  /// the frame's targets, aligns the heading of the robot with the human's (floating base: the
  /// base takes the orientation its mapped link asks for; fixed base: the human data are turned
  /// about the vertical), then iterates the step on these targets, held still, until the
  /// posture stops moving, root to leaves with each link's error capped (the options'
  /// initialization* fields). Returns the status of the last iteration. Throws if the frame's
  /// targets are bad.
  Status initialize(const HumanFrame& frame) {
    const detail::IterationResult r =
        detail::initialize(core_, frame, detail::InitializationParameters::from(core_.options));
    initializationIterations_ = r.iterations;
    return r.status;
  }

  /// Starts over: every joint back to 0 (clamped into its limits), then initialize(frame). The
  /// way out of a constrained local minimum that streaming cannot leave by itself, e.g. a wrist
  /// pinned at one limit while its target lies the long way round, after a suit glitch threw
  /// every segment far beyond the robot's range (docs/reliability.md: 6 such traps in 10⁶
  /// faulty ticks, all left by restart). The output jumps: a host ramps it in (or filters it).
  /// Throws as initialize() does. Not for the control loop's tick: it iterates up to
  /// options().initializationIterations steps per stage.
  Status restart(const HumanFrame& frame) {
    Pose& base = core_.out.base;
    if (core_.model.floatingBase()) base = Pose{orthonormalize(base.R), base.p};
    core_.out.joints.setZero();
    core_.keepWithinLimits();
    core_.out.velocity.setZero();
    return initialize(frame);
  }

  /// Weight w_i of mapped link `link` from the next step on (finite, ≥ 0; 0 takes the link out
  /// of the cost), e.g. from a GainSchedule blending link groups in and out. Returns false and
  /// changes nothing for a bad index or value.
  bool setLinkWeight(int link, double weight) noexcept {
    if (link < 0 || link >= linkCount() || !(weight >= 0.0) || !std::isfinite(weight)) return false;
    core_.targets.link(link).weight = weight;
    return true;
  }
  /// The weight of mapped link `link`; NaN for a bad index.
  double linkWeight(int link) const noexcept {
    return validLink(link) ? core_.targets.link(link).weight : kNaN;
  }

  /// Number of static steps the last initialize() took.
  int initializationIterations() const { return initializationIterations_; }

  // ------------------------------------------------------------------ the tick (noexcept)

  /// Target of mapped link `link`: the human segment's world orientation and angular velocity.
  /// A matrix that is not a finite rotation (isRotation) marks the target invalid: step() then
  /// holds the output until a valid one arrives.
  Status setTarget(int link, const Matrix3& I_R_H, const Vector3& I_omega_H) noexcept {
    return core_.targets.setTarget(link, I_R_H, I_omega_H, core_.options.maxAngularVelocity);
  }

  /// Quaternion form. A quaternion whose norm is within kStreamedQuaternionTolerance (10 %) of
  /// 1 is normalised (suits stream single-precision values); any other, or a non-finite one,
  /// marks the target invalid.
  Status setTarget(int link, const Quaternion& I_q_H, const Vector3& I_omega_H) noexcept {
    return core_.targets.setTarget(link, I_q_H, I_omega_H, core_.options.maxAngularVelocity);
  }

  /// All targets from one human frame (each link reads its segment). Missing angular
  /// velocities (an empty vector) count as zero. Returns InvalidTarget if any link's target is
  /// bad; the others are still taken.
  Status setTargets(const HumanFrame& frame) noexcept {
    return core_.targets.setTargets(frame, core_.options);
  }

  /// Moves the base position target by a constant from now on (BasePositionTracking::offset):
  /// e.g. to keep the target where the robot stands after the host placed it on the ground.
  void setBasePositionOffset(const Vector3& offset) noexcept {
    if (!offset.allFinite()) return;
    core_.targets.moveBasePositionTarget(offset - core_.options.basePosition.offset);
    core_.options.basePosition.offset = offset;
  }

  /// Base position target (world) and its velocity, when base position tracking is enabled.
  void setBasePositionTarget(const Vector3& position, const Vector3& velocity) noexcept {
    core_.targets.setBasePositionTarget(position, velocity);
  }

  /// One tick: solve the QP at the current posture and integrate over dt (the caller's dt,
  /// never a clock, so that runs replay exactly).
  Status step(double dt) noexcept { return core_.advance(dt, core_.plainShaping()); }

  /// setTargets(input.frame), then step(input.dt); output() then holds the result.
  Status tick(const TickInput& input) noexcept {
    setTargets(input.frame);
    return step(input.dt);
  }

  /// Iterates the tick on the current targets, held still (no feed-forward), until the posture
  /// stops moving (the iteration's full step, max |Δs| in rad or m, at most
  /// options().settleTolerance) or options().settleIterations iterations: the optimum of this
  /// frame nearest the current posture, the "static optimum" that one step per frame only
  /// approaches. For offline work (`retarget run --converge`), where the closest fit matters
  /// more than the robot's speed: every constraint holds in each iteration, over dt, so the
  /// position limits hold, but the joint velocity limits bound each iteration, not the settle,
  /// and the posture may move faster than they allow. With an error map that has a potential
  /// (the three shipped ones), each step is shortened (halved, up to 10 times) until the
  /// weighted potential does not rise: a full Gauss–Newton step can overshoot on these
  /// large-residual problems and cycle between two postures. Call it after step(dt) on the same
  /// targets; ν then reports the whole tick's motion over dt (joints exactly, the base to first
  /// order). Allocates nothing.
  Status settle(double dt) noexcept {
    const detail::IterationResult r = detail::settle<ErrorMap>(
        core_, dt, detail::SettleParameters::from(core_.options), settled_, settleStep_);
    settleIterations_ = r.iterations;
    return r.status;
  }

  /// Iterations the last settle() took (a settle that ends at options().settleIterations has
  /// not converged).
  int settleIterations() const { return settleIterations_; }

  /// Angle (rad) between each mapped link's orientation at the current output and its current
  /// target; recomputes forward kinematics (about as costly as that).
  const Eigen::VectorXd& trackingErrors() noexcept {
    forwardKinematics<KinematicsScope::Rotations>(core_.model, core_.data, core_.out.base,
                                                  core_.out.joints);
    for (int i = 0; i < linkCount(); ++i)  // the same angle as the link's
      errors_[i] = angleBetween(core_.targets.target(i), core_.bodyOrientation(i));
    return errors_;
  }

  // ------------------------------------------------------------------ outputs

  /// The last tick's result, whole (a host logs or replays a tick by copying it).
  const TickOutput& output() const { return core_.out; }
  const Eigen::VectorXd& jointPositions() const { return core_.out.joints; }  // variables() order
  auto jointVelocities() const { return core_.out.jointVelocities(); }
  const Eigen::VectorXd& velocity() const { return core_.out.velocity; }  // ν of the last step
  const Pose& basePose() const { return core_.out.base; }
  Status status() const { return core_.out.status; }
  /// Which constraints the last step relaxed because their rows could not all hold with the
  /// others (Status::ConstraintsInfeasible): bit k is the k-th type of Constraints...; 0 when
  /// none. Relaxed last-first, so the first constraints listed have priority.
  std::uint32_t relaxedConstraints() const { return core_.out.relaxedConstraints; }
  QpStatus qpStatus() const { return core_.out.qpStatus; }
  /// Which form of the QP the steps solve: QpPath::Tree (TreeOrDense with a bounds-only step
  /// and no shared variables) or QpPath::Dense. Fixed when the retargeter is built.
  QpPath qpPath() const { return core_.qp.path; }
  /// The last step's QP, in that form (StepProblem::assembled() gives H and g either way).
  const StepProblem& qpProblem() const { return core_.qp; }
  const QpSolution& qpSolution() const { return core_.solution; }
  /// The QP solver, for its settings (e.g. backend().dense().options with TreeOrDense); its
  /// sizes are the retargeter's.
  const Backend& backend() const { return core_.backend; }
  Backend& backend() { return core_.backend; }

  /// R*_i: the desired world orientation of mapped link i (heading alignment included); the
  /// identity for a bad index.
  Matrix3 targetOrientation(int link) const {
    if (!validLink(link)) return Matrix3::Identity();
    return core_.targets.target(link) * core_.targets.link(link).body_R_frame;
  }
  /// ω*_i; zero for a bad index.
  Vector3 targetAngularVelocity(int link) const {
    return validLink(link) ? core_.targets.angularVelocity(link) : Vector3::Zero();
  }
  /// Heading rotation applied to the human data (fixed base; identity for a floating base).
  const Matrix3& headingAlignment() const { return core_.targets.heading(); }

  const Model& model() const { return core_.model; }
  const LinkMap& linkMap() const { return core_.map; }
  const Options& options() const { return core_.options; }
  int linkCount() const { return core_.targets.linkCount(); }
  /// Frame index in the model of mapped link i; −1 for a bad index.
  int linkFrame(int link) const { return validLink(link) ? core_.targets.link(link).frame : -1; }

  /// A constraint, for its settings between ticks (limits, stances, speeds). What it writes is
  /// laid out when the retargeter is built: a change of its row count (a foot added) makes
  /// every step return Status::InvalidConstraints and hold, rather than write out of range.
  template <class C>
  C& constraint() {
    return std::get<C>(core_.constraints);
  }
  template <class C>
  const C& constraint() const {
    return std::get<C>(core_.constraints);
  }

 private:
  static constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

  bool validLink(int link) const { return link >= 0 && link < linkCount(); }

  void sizeWorkspaces() {
    const Model& model = core_.model;
    settled_.setZero(model.nv());
    settleStep_.setZero(model.variableCount());
    errors_.setZero(linkCount());
  }

  Core core_;
  Eigen::VectorXd settled_, settleStep_, errors_;  // settle()'s and trackingErrors()' workspaces
  int initializationIterations_ = 0, settleIterations_ = 0;
};

/// The common case: geodesic error, the tree or dense active-set QP, joint position and
/// velocity limits.
using DefaultRetargeter =
    Retargeter<LogMap, TreeOrDense<ActiveSet>, JointPositionLimits, JointVelocityLimits>;

}  // namespace retarget
