#pragma once
// Retargeter<ErrorMap, Backend, Constraints...>: the dynamical inverse kinematics of DESIGN §2.3,
// one QP per tick.
//
// Per mapped link i, with desired orientation R*_i = I_R_Hi · Hi_R_Ri and desired angular
// velocity ω*_i = I_ω_Hi, the step solves
//
//   ν = argmin Σ_i w_i ‖J_i ν − y_i‖² + ‖Λ ν‖²   subject to the constraints' bounds and rows,
//   y_i = K_i E_i + c ω*_i,   E_i = ErrorMap::error(R*_i, R_i(q)),
//
// i.e. the paper's law V_i + K_i E_i = 0 in least squares, then integrates ν over dt. How the
// target's own motion enters (the coefficient c) depends on when the targets hold:
//  - TargetTiming::EndOfStep (default): the targets set before step(dt) are where the robot
//    should be at the end of the step (the newest suit sample). The error at the start of the
//    step is E_i − ω*_i dt, so y_i = K_i E_i + (1 − K_i dt) ω*_i. With the default deadbeat gain
//    K_i = 1/dt this is y_i = E_i / dt: the step lands on the target, to first order, and the
//    feed-forward is exact over the interval (DESIGN §6: an order of magnitude more accurate
//    than the textbook form at the same cost).
//  - TargetTiming::StartOfStep: the textbook form, E and ω* both at the start, explicit Euler:
//    y_i = K_i E_i + ω*_i.
// K_i is capped at 1/dt (beyond that a step would overshoot). ν = (v_B, ω_B, ṡ) for a floating
// base, ṡ for a fixed one. Integration: s ← s + ṡ dt, p_B ← p_B + v_B dt,
// R_B ← exp([ω_B]× dt) R_B.
//
// The tick (setTarget, setTargets, step, trackingErrors) is noexcept and allocates nothing.
// Bad input is rejected with a status and the output held: dt not finite or ≤ 0, targets that
// are not finite rotations. Outputs never contain NaN and never leave the model's joint limits.

#include <Eigen/Core>
#include <algorithm>
#include <array>
#include <cmath>
#include <concepts>
#include <cstdint>
#include <string>
#include <tuple>
#include <utility>
#include <vector>

#include "retarget/constraints/constraint.hpp"
#include "retarget/constraints/joint_position_limits.hpp"
#include "retarget/constraints/joint_velocity_limits.hpp"
#include "retarget/core/error.hpp"
#include "retarget/kinematics/forward_kinematics.hpp"
#include "retarget/kinematics/jacobian.hpp"
#include "retarget/lie/rotation_error.hpp"
#include "retarget/lie/so3.hpp"
#include "retarget/qp/active_set.hpp"
#include "retarget/qp/backend.hpp"
#include "retarget/qp/tree_active_set.hpp"
#include "retarget/retargeting/human_frame.hpp"
#include "retarget/retargeting/link_map.hpp"

namespace retarget {

enum class Status : std::uint8_t {
  Ok,
  ConstraintsInfeasible,  // the constraints' rows cannot all hold: bounds kept, rows relaxed
  IterationLimit,         // QP stopped at its iteration bound, even with the rows relaxed: held
  InvalidTimeStep,        // dt not finite or ≤ 0: output held, velocities zero
  InvalidTarget,          // a target is not a finite rotation (or was never set): output held
  SolverFailure,          // the QP failed (should not happen with a regularised cost): held
};

inline const char* toString(Status status) {
  switch (status) {
    case Status::Ok:
      return "ok";
    case Status::ConstraintsInfeasible:
      return "constraints infeasible (rows relaxed, limits held)";
    case Status::IterationLimit:
      return "QP iteration limit";
    case Status::InvalidTimeStep:
      return "invalid time step";
    case Status::InvalidTarget:
      return "invalid target";
    case Status::SolverFailure:
      return "QP solver failure";
  }
  return "unknown";
}

/// When the targets set before a step hold (see the header comment).
enum class TargetTiming : std::uint8_t { EndOfStep, StartOfStep };

/// Optional tracking of a human segment's position by the floating base (DESIGN §2, issue 4):
/// p*_B = scale · p_H + offset, with its own weight and gain.
struct BasePositionTracking {
  bool enabled = false;
  int segment = -1;                  // index in HumanFrame::positions
  double scale = 1.0;                // robot / human size ratio (e.g. leg lengths)
  Vector3 offset = Vector3::Zero();  // world, metres, added after scaling
  double weight = 1.0;
  double gain = kDeadbeatGain;
};

struct RetargeterOptions {
  double regularization = 1e-4;  // λ in ‖Λν‖² = λ Σ ṡ² (joints); > 0 keeps the QP's H SPD
  double baseRegularization = 1e-4;  // the same for the six base velocities
  double feedForward = 1.0;          // c scale on ω* (0: feedback only)
  // rad/s: a target angular velocity longer than this is scaled down to it (a glitching suit
  // must not throw the feed-forward; human segments peak near 30 rad/s)
  double maxAngularVelocity = 100.0;
  TargetTiming timing = TargetTiming::EndOfStep;
  int substeps = 1;  // QP solves per step(dt), each over dt / substeps with the same targets
  bool alignHeading = true;                // initialize(): turn the robot to the human's heading
  int initializationIterations = 300;      // initialize(): at most this many static steps
  double initializationTolerance = 1e-11;  // ... until max |Δs| (rad or m) falls below this
  double initializationErrorCap = 0.3;     // rad: cap on each link's error while initialising
  int settleIterations = 1000;             // settle(): at most this many iterations
  double settleTolerance = 1e-9;           // ... until max |Δs| (rad or m) falls below this
  BasePositionTracking basePosition;
  // With an exact Backend (enforcesInequalities), no constraint rows (bounds only) and no two
  // joints on one variable: the QP is solved on the kinematic tree (TreeActiveSet, O(bodies)
  // per solve, H never formed) instead of by Backend, to the same solution up to round-off.
  // false: always Backend, which also keeps qpProblem().H and .g assembled every step.
  bool treeSolver = true;
};

template <RotationError ErrorMap = LogMap, QpBackend Backend = ActiveSet,
          RetargetingConstraint... Constraints>
class Retargeter {
  static_assert(Backend::enforcesInequalities ||
                    !((Constraints::needsRows || WritesEqualityRows<Constraints>) || ...),
                "this QP backend ignores general rows (A x <= b), and a constraint of this "
                "Retargeter needs them: use the ActiveSet backend or drop that constraint");

 public:
  using Options = RetargeterOptions;

  /// Builds every constraint from the model (each constraint type must be constructible from
  /// `const Model&`). Throws retarget::Error naming the map entry or option at fault.
  Retargeter(Model model, LinkMap map,
             Options options = {}) requires(std::constructible_from<Constraints, const Model&>&&...)
      : model_(std::move(model)),
        data_(model_),
        map_(std::move(map)),
        options_(options),
        constraints_(Constraints(model_)...) {
    setUp();
  }

  /// Takes configured constraint instances (e.g. a LinearJointCoupling with its rows).
  Retargeter(Model model, LinkMap map, Options options, Constraints... constraints)
      : model_(std::move(model)),
        data_(model_),
        map_(std::move(map)),
        options_(options),
        constraints_(std::move(constraints)...) {
    setUp();
  }

  // ------------------------------------------------------------------ set-up (may throw)

  /// Sets the robot's posture; joints are clamped into their limits. Throws on a wrong size or
  /// non-finite values.
  void setConfiguration(const Pose& base, const Eigen::VectorXd& s) {
    if (s.size() != model_.variableCount())
      throw Error("Retargeter::setConfiguration: robot '" + model_.name() + "' has " +
                  std::to_string(model_.variableCount()) + " joint coordinates, got " +
                  std::to_string(s.size()));
    if (!s.allFinite() || !base.p.allFinite() || !base.R.allFinite())
      throw Error("Retargeter::setConfiguration: non-finite configuration");
    base_ = model_.floatingBase() ? Pose{orthonormalize(base.R), base.p} : base;
    s_ = s;
    keepWithinLimits();
    nu_.setZero();
  }

  /// Starts streaming on the right posture (DESIGN §6, "a good first frame"): sets the frame's
  /// targets, aligns the heading of the robot with the human's (floating base: the base takes
  /// the orientation its mapped link asks for; fixed base: the human data are turned about the
  /// vertical), then iterates the step on these targets, held still, until the posture stops
  /// moving. Returns the status of the last iteration. Throws if the frame's targets are bad.
  Status initialize(const HumanFrame& frame) {
    if (setTargets(frame) != Status::Ok)
      throw Error(
          "Retargeter::initialize: the first frame is missing segments or holds a "
          "non-finite or non-unit orientation (" +
          firstInvalidTarget() + ")");
    if (options_.alignHeading) alignHeading();
    for (std::size_t i = 0; i < links_.size(); ++i) omegaStar_[i].setZero();
    const Vector3 velocityTarget = baseVelocityTarget_;
    baseVelocityTarget_.setZero();
    Status status = Status::Ok;
    initializationIterations_ = 0;
    errorClip_ = options_.initializationErrorCap;
    // Root to leaves: stage d weights only the links with at most d mapped ancestors, so each
    // joint is settled from its own link once its parents are right. All at once, the errors of
    // distal links (which wrap at π) can drive a proximal joint the wrong way onto its limit,
    // a local minimum the step cannot leave.
    // A last stage (maxDepth_ + 1) lifts the error cap, so that the posture converges to the
    // minimum of the error itself even where some errors stay large (postures beyond limits).
    for (int stage = 0; stage <= maxDepth_ + 1 && !failed(status); ++stage) {
      activeDepth_ = stage;
      const bool last = stage == maxDepth_ + 1;
      if (last) errorClip_ = std::numeric_limits<double>::infinity();
      const double tolerance = last ? options_.initializationTolerance : 1e-6;
      for (int it = 0; it < options_.initializationIterations; ++it) {
        previous_ = s_;
        const Pose previousBase = base_;
        status = step(1.0);  // dt only scales ν here; 1 s lets velocity limits pass big moves
        ++initializationIterations_;
        if (failed(status)) break;
        if (!(movedSince(previousBase) > tolerance)) break;
      }
    }
    activeDepth_ = std::numeric_limits<int>::max();
    errorClip_ = std::numeric_limits<double>::infinity();
    setTargets(frame);  // restores the angular velocities
    baseVelocityTarget_ = velocityTarget;
    nu_.setZero();
    return status;
  }

  /// Starts over: every joint back to 0 (clamped into its limits), then initialize(frame). The
  /// way out of a constrained local minimum that streaming cannot leave by itself, e.g. a wrist
  /// pinned at one limit while its target lies the long way round, after a suit glitch threw
  /// every segment far beyond the robot's range (docs/reliability.md: 6 such traps in 10⁶
  /// faulty ticks, all left by restart). The output jumps: a host ramps it in (or filters it).
  /// Throws as initialize() does.
  Status restart(const HumanFrame& frame) {
    setConfiguration(base_, Eigen::VectorXd::Zero(model_.variableCount()));
    return initialize(frame);
  }

  /// Weight w_i of mapped link `link` from the next step on (finite, ≥ 0; 0 takes the link out
  /// of the cost), e.g. from a GainSchedule blending link groups in and out. Returns false and
  /// changes nothing for a bad index or value.
  bool setLinkWeight(int link, double weight) noexcept {
    if (link < 0 || link >= linkCount() || !(weight >= 0.0) || !std::isfinite(weight)) return false;
    links_[static_cast<std::size_t>(link)].weight = weight;
    return true;
  }
  double linkWeight(int link) const { return links_[static_cast<std::size_t>(link)].weight; }

  /// Number of static steps the last initialize() took.
  int initializationIterations() const { return initializationIterations_; }

  // ------------------------------------------------------------------ the tick (noexcept)

  /// Target of mapped link `link`: the human segment's world orientation and angular velocity.
  /// A matrix that is not a finite rotation (‖RᵀR − I‖ > 1e-6) marks the target invalid: step()
  /// then holds the output until a valid one arrives.
  Status setTarget(int link, const Matrix3& I_R_H, const Vector3& I_omega_H) noexcept {
    if (link < 0 || link >= linkCount()) return Status::InvalidTarget;
    const bool valid =
        I_R_H.allFinite() && I_omega_H.allFinite() &&
        (I_R_H.transpose() * I_R_H - Matrix3::Identity()).cwiseAbs().maxCoeff() < 1e-6 &&
        I_R_H.determinant() > 0.0;
    return storeTarget(link, valid, valid ? Quaternion(I_R_H).normalized() : Quaternion::Identity(),
                       I_omega_H);
  }

  /// Quaternion form. A quaternion whose norm is within 10 % of 1 is normalised (suits stream
  /// single-precision values); any other, or a non-finite one, marks the target invalid.
  Status setTarget(int link, const Quaternion& I_q_H, const Vector3& I_omega_H) noexcept {
    if (link < 0 || link >= linkCount()) return Status::InvalidTarget;
    const double norm = I_q_H.norm();
    const bool valid = std::isfinite(norm) && std::abs(norm - 1.0) <= 0.1 && I_omega_H.allFinite();
    const Quaternion q = valid ? Quaternion(I_q_H.coeffs() * (1.0 / norm)) : Quaternion::Identity();
    return storeTarget(link, valid, q, I_omega_H);
  }

  /// All targets from one human frame (each link reads its segment). Missing angular
  /// velocities (an empty vector) count as zero. Returns InvalidTarget if any link's target is
  /// bad; the others are still taken.
  Status setTargets(const HumanFrame& frame) noexcept {
    Status status = Status::Ok;
    const int segments = frame.segmentCount();
    const bool haveVelocities = !frame.angularVelocities.empty();
    updateTurn(frame);
    for (int i = 0; i < linkCount(); ++i) {
      const int seg = links_[i].segment;
      Status s = Status::InvalidTarget;
      if (seg < segments &&
          (!haveVelocities || seg < static_cast<int>(frame.angularVelocities.size())))
        s = setTarget(i, frame.orientations[seg],
                      haveVelocities ? frame.angularVelocities[seg] : Vector3::Zero().eval());
      else
        storeTarget(i, false, Quaternion::Identity(), Vector3::Zero());
      if (s != Status::Ok) status = s;
    }
    const BasePositionTracking& bp = options_.basePosition;
    if (bp.enabled) {
      if (bp.segment < static_cast<int>(frame.positions.size()) &&
          frame.positions[bp.segment].allFinite())
        setBasePositionTarget(bp.scale * (world_R_human_ * frame.positions[bp.segment]) + bp.offset,
                              Vector3::Zero());
      else
        status = Status::InvalidTarget;
    }
    return status;
  }

  /// Moves the base position target by a constant from now on (BasePositionTracking::offset):
  /// e.g. to keep the target where the robot stands after the host placed it on the ground.
  void setBasePositionOffset(const Vector3& offset) noexcept {
    if (!offset.allFinite()) return;
    basePositionTarget_ += offset - options_.basePosition.offset;
    options_.basePosition.offset = offset;
  }

  /// Base position target (world) and its velocity, when base position tracking is enabled.
  void setBasePositionTarget(const Vector3& position, const Vector3& velocity) noexcept {
    if (!position.allFinite() || !velocity.allFinite()) return;
    basePositionTarget_ = position;
    baseVelocityTarget_ = velocity;
    haveBasePositionTarget_ = true;
  }

  /// One tick: solve the QP at the current posture and integrate over dt (the caller's dt,
  /// never a clock, so that runs replay exactly).
  Status step(double dt) noexcept {
    relaxed_ = 0;
    if (!(dt > 0.0) || !std::isfinite(dt)) return hold(Status::InvalidTimeStep);
    if (invalidTargets_ > 0) return hold(Status::InvalidTarget);
    // Substeps: the same targets, dt split evenly; each substep re-linearises, so a large
    // error converges further within the tick (velocity and position limits hold per
    // substep, hence over the tick). ν reports the mean velocity over the tick.
    const int substeps = options_.substeps;
    const double h = dt / substeps;
    Status status = Status::Ok;
    for (int k = 0; k < substeps; ++k) {
      const Status s = substep(h);
      if (s == Status::SolverFailure) return hold(s);
      if (s != Status::Ok) status = s;
      if (substeps > 1) {
        if (k == 0)
          meanNu_ = nu_;
        else
          meanNu_ += nu_;
      }
    }
    if (substeps > 1) nu_ = meanNu_ / substeps;
    status_ = status;
    return status;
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
    if (!(dt > 0.0) || !std::isfinite(dt)) return hold(Status::InvalidTimeStep);
    if (invalidTargets_ > 0) return hold(Status::InvalidTarget);
    settled_ = nu_;  // the step before
    const double feedForward = options_.feedForward;
    options_.feedForward = 0.0;  // targets held still: ω* would push past them every iteration
    Status status = Status::Ok;
    settleIterations_ = 0;
    double merit = potential(dt);
    while (settleIterations_ < options_.settleIterations) {
      previous_ = s_;
      const Pose start = base_;
      const Status s = step(dt);
      ++settleIterations_;
      if (s != Status::Ok) status = s;
      if (failed(s)) break;
      double change = movedSince(start);
      double scale = 1.0;
      if constexpr (RotationErrorWithPotential<ErrorMap>) {
        settleStep_ = s_ - previous_;
        const Vector3 dp = base_.p - start.p, dr = log(base_.R * start.R.transpose());
        double next = potential(dt);
        const double slack = 1e-15 * (1.0 + merit);  // round-off of the sum
        for (int halvings = 0; next > merit + slack && halvings < 10; ++halvings) {
          scale *= 0.5;
          s_ = previous_ + scale * settleStep_;  // between two postures within the limits
          if (model_.floatingBase()) base_ = Pose{exp(scale * dr) * start.R, start.p + scale * dp};
          next = potential(dt);
        }
        if (next > merit + slack) {  // no step along the direction lowers it: stationary
          s_ = previous_;
          base_ = start;
          break;
        }
        // A full step that lowers it by no more than round-off: stationary too (in a flat
        // valley, the step can wander at 1e-8 rad for ever with the sum unchanged to 12 digits).
        if (scale == 1.0 && merit - next <= 1e-15 * (1.0 + merit)) change = 0.0;
        merit = next;
      }
      settled_ += scale * nu_;
      if (!(change > options_.settleTolerance)) break;
    }
    options_.feedForward = feedForward;
    nu_ = settled_;
    status_ = status;
    return status;
  }

  /// Iterations the last settle() took (a settle that ends at options().settleIterations has
  /// not converged).
  int settleIterations() const { return settleIterations_; }

  /// Angle (rad) between each mapped link's orientation at the current output and its current
  /// target; recomputes forward kinematics (about as costly as that).
  const Eigen::VectorXd& trackingErrors() noexcept {
    forwardKinematics<KinematicsScope::Rotations>(model_, data_, base_, s_);
    for (int i = 0; i < linkCount(); ++i)
      errors_[i] = angleBetween(targetR_[i], bodyOrientation(i));  // the same angle as the link's
    return errors_;
  }

  // ------------------------------------------------------------------ outputs

  const Eigen::VectorXd& jointPositions() const { return s_; }  // model.variables() order
  auto jointVelocities() const { return nu_.tail(model_.variableCount()); }
  const Eigen::VectorXd& velocity() const { return nu_; }  // ν of the last step
  const Pose& basePose() const { return base_; }
  Status status() const { return status_; }
  /// Which constraints the last step relaxed because their rows could not all hold with the
  /// others (Status::ConstraintsInfeasible): bit k is the k-th type of Constraints...; 0 when
  /// none. Relaxed last-first, so the first constraints listed have priority.
  std::uint32_t relaxedConstraints() const { return relaxed_; }
  QpStatus qpStatus() const { return qpStatus_; }
  const QpSolution& qpSolution() const { return solution_; }
  /// The step's QP in dense form: bounds always, H and g only when Backend solved it
  /// (usesTreeSolver() false).
  const QpProblem& qpProblem() const { return problem_; }
  /// Whether the step's QP is solved on the tree (Options::treeSolver), and that problem.
  bool usesTreeSolver() const { return useTree_; }
  const TreeQpProblem& treeQpProblem() const { return tree_; }
  const Backend& backend() const { return backend_; }
  /// The QP solver, for its settings (e.g. ActiveSet::options); its sizes are the retargeter's.
  /// Bounds-only steps go to treeBackend() instead when usesTreeSolver().
  Backend& backend() { return backend_; }
  const TreeActiveSet& treeBackend() const { return treeBackend_; }
  /// The tree solver, for its settings (TreeActiveSet::options).
  TreeActiveSet& treeBackend() { return treeBackend_; }

  /// R*_i: the desired world orientation of mapped link i (heading alignment included).
  Matrix3 targetOrientation(int link) const { return targetR_[link] * links_[link].body_R_frame; }
  const Vector3& targetAngularVelocity(int link) const { return omegaStar_[link]; }
  /// Heading rotation applied to the human data (fixed base; identity for a floating base).
  const Matrix3& headingAlignment() const { return heading_; }

  const Model& model() const { return model_; }
  const LinkMap& linkMap() const { return map_; }
  const Options& options() const { return options_; }
  int linkCount() const { return static_cast<int>(links_.size()); }
  /// Frame index in the model of mapped link i.
  int linkFrame(int link) const { return links_[link].frame; }

  template <class C>
  C& constraint() {
    return std::get<C>(constraints_);
  }
  template <class C>
  const C& constraint() const {
    return std::get<C>(constraints_);
  }

 private:
  static bool failed(Status s) {
    return s == Status::InvalidTarget || s == Status::InvalidTimeStep || s == Status::SolverFailure;
  }

  struct CostJoint {  // a revolute joint's body and column, and its range in costAncestors_
    int body, column, ancestorsBegin, ancestorsEnd;
  };
  struct CostAncestor {  // a revolute joint above it
    int body, column;
  };

  struct ResolvedLink {
    int frame = 0, body = 0, segment = 0;
    Matrix3 body_R_frame;
    // H_R_R · body_R_frameᵀ: human segment → the robot link's body, so that every tick compares
    // body orientations (the angle and the world-frame error are the same as the link's) and
    // saves a 3 × 3 product per link.
    Quaternion H_q_B;
    double weight = 1.0, gain = kDeadbeatGain;
    int depth = 0;  // number of mapped links on bodies strictly above this link's body
  };

  void setUp() {
    const std::string where = "Retargeter for robot '" + model_.name() + "'";
    auto positiveFinite = [&](double v, const std::string& name) {
      if (!(v > 0.0) || !std::isfinite(v))
        throw Error(where + ": option '" + name + "' must be finite and > 0, got " +
                    std::to_string(v));
    };
    positiveFinite(options_.regularization, "regularization");
    positiveFinite(options_.baseRegularization, "baseRegularization");
    if (!std::isfinite(options_.feedForward))
      throw Error(where + ": option 'feedForward' must be finite");
    if (!(options_.maxAngularVelocity > 0.0))  // +∞ allowed: no cap
      throw Error(where + ": option 'maxAngularVelocity' must be > 0");
    if (options_.substeps < 1) throw Error(where + ": option 'substeps' must be ≥ 1");
    if (options_.initializationIterations < 1)
      throw Error(where + ": option 'initializationIterations' must be ≥ 1");
    if (options_.settleIterations < 1)
      throw Error(where + ": option 'settleIterations' must be ≥ 1");
    if (!(options_.settleTolerance >= 0.0))
      throw Error(where + ": option 'settleTolerance' must be ≥ 0");
    if (map_.links.empty()) throw Error(where + ": the link map has no links");
    const int segments = static_cast<int>(map_.segments.size());
    for (std::size_t i = 0; i < map_.links.size(); ++i) {
      const MappedLink& m = map_.links[i];
      const std::string entry =
          where + ": link map entry " + std::to_string(i) + " (robot link '" + m.robotLink + "')";
      const int frame = model_.findFrame(m.robotLink);
      if (frame < 0) throw Error(entry + ": the robot has no such link");
      if (m.segment < 0 || m.segment >= segments)
        throw Error(entry + ": segment index " + std::to_string(m.segment) + " is not one of the " +
                    std::to_string(segments) + " segments of the map");
      if (!m.H_R_R.allFinite() ||
          (m.H_R_R.transpose() * m.H_R_R - Matrix3::Identity()).cwiseAbs().maxCoeff() > 1e-6 ||
          m.H_R_R.determinant() <= 0.0)
        throw Error(entry + ": H_R_R is not a rotation matrix");
      if (!(m.weight >= 0.0) || !std::isfinite(m.weight))
        throw Error(entry + ": weight must be finite and ≥ 0");
      if (!(m.gain > 0.0)) throw Error(entry + ": gain must be > 0 (use kDeadbeatGain for 1/dt)");
      for (std::size_t j = 0; j < i; ++j)
        if (map_.links[j].robotLink == m.robotLink)
          throw Error(entry + ": the link is already mapped by entry " + std::to_string(j));
      const Frame& f = model_.frame(frame);
      links_.push_back({frame, f.body, m.segment, f.body_M_frame.R,
                        (Quaternion(m.H_R_R).normalized() *
                         Quaternion(f.body_M_frame.R).normalized().conjugate())
                            .normalized(),
                        m.weight, m.gain});
    }
    std::vector<char> mapped(static_cast<std::size_t>(model_.bodyCount()), 0);
    for (const ResolvedLink& l : links_) mapped[l.body] = 1;
    for (ResolvedLink& l : links_) {
      for (int b = model_.body(l.body).parent; b >= 0; b = model_.body(b).parent)
        l.depth += mapped[b];
      maxDepth_ = std::max(maxDepth_, l.depth);
    }
    const Matrix3& W = map_.robotWorld_R_humanWorld;
    if (!W.allFinite() || (W.transpose() * W - Matrix3::Identity()).cwiseAbs().maxCoeff() > 1e-6 ||
        W.determinant() <= 0.0)
      throw Error(where + ": the link map's robotWorld_R_humanWorld is not a rotation matrix");
    world_R_human_ = orthonormalize(W);
    setLeft(world_R_human_);
    if (map_.headingLink < -1 || map_.headingLink >= linkCount())
      throw Error(where + ": headingLink " + std::to_string(map_.headingLink) +
                  " is not a link map entry");
    const BasePositionTracking& bp = options_.basePosition;
    if (bp.enabled) {
      if (!model_.floatingBase())
        throw Error(where + ": base position tracking needs a floating base");
      if (bp.segment < 0 || bp.segment >= segments)
        throw Error(where + ": basePosition.segment " + std::to_string(bp.segment) +
                    " is not a segment of the map");
      positiveFinite(bp.scale, "basePosition.scale");
      positiveFinite(bp.weight, "basePosition.weight");
      if (!bp.offset.allFinite()) throw Error(where + ": basePosition.offset must be finite");
      if (!(bp.gain > 0.0)) throw Error(where + ": basePosition.gain must be > 0");
    }

    const int nv = model_.nv(), links = linkCount();
    int rows = 0, equalities = 0, k = 0;
    std::apply(
        [&](const auto&... c) {
          ((rowBlocks_[k++] = {rows, c.rows(), equalities, equalityRowsOf(c)}, rows += c.rows(),
            equalities += equalityRowsOf(c)),
           ...);
        },
        constraints_);
    problem_.resize(nv, rows, equalities);
    rowsBackup_.A.setZero(rows, nv);
    rowsBackup_.b.setZero(rows);
    rowsBackup_.C.setZero(equalities, nv);
    rowsBackup_.d.setZero(equalities);
    solution_.resize(nv, rows, equalities);
    backend_.reserve(nv, rows, equalities);
    subtreeWeight_.setZero(model_.bodyCount());
    subtreeTarget_.setZero(3, model_.bodyCount());
    // The (joint, ancestor joint) pairs of buildCost, flattened once: a walk up the parent
    // links per joint and tick was a chain of dependent loads.
    for (int b = 1; b < model_.bodyCount(); ++b) {
      const Body& body = model_.body(b);
      if (body.type == JointType::Prismatic) continue;
      CostJoint joint{b, model_.column(body.variable), static_cast<int>(costAncestors_.size()), 0};
      for (int a = body.parent; a > 0; a = model_.body(a).parent)
        if (model_.body(a).type != JointType::Prismatic)
          costAncestors_.push_back({a, model_.column(model_.body(a).variable)});
      joint.ancestorsEnd = static_cast<int>(costAncestors_.size());
      costJoints_.push_back(joint);
    }
    // What buildCost may skip: clearing H (no column shared by two joints) and scaling the axes
    // (every multiplier 1); mimic joints do both.
    std::vector<char> taken(static_cast<std::size_t>(nv), 0);
    costWritesOnce_ = unitMultipliers_ = true;
    for (const CostJoint& joint : costJoints_) {
      char& t = taken[static_cast<std::size_t>(joint.column)];
      if (t) costWritesOnce_ = false;
      t = 1;
      if (model_.body(joint.body).multiplier != 1.0) unitMultipliers_ = false;
    }
    scaledAxis_.assign(static_cast<std::size_t>(model_.bodyCount()), Vector3::Zero());
    useTree_ = options_.treeSolver && Backend::enforcesInequalities && rows == 0 &&
               equalities == 0 && costWritesOnce_;
    if (useTree_) {
      tree_.resize(model_.bodyCount(), nv);
      for (int b = 1; b < model_.bodyCount(); ++b) {
        const Body& body = model_.body(b);
        tree_.parent[b] = body.parent;
        tree_.column[b] = body.type == JointType::Prismatic ? -1 : model_.column(body.variable);
      }
      tree_.rootColumn = model_.floatingBase() ? 3 : -1;
      tree_.diagonal.head(model_.baseDofs()).setConstant(options_.baseRegularization);
      tree_.diagonal.tail(model_.variableCount()).setConstant(options_.regularization);
      treeBackend_.reserve(tree_);
    }
    s_.setZero(model_.variableCount());
    previous_ = s_;
    nu_.setZero(nv);
    meanNu_.setZero(nv);
    settled_.setZero(nv);
    settleStep_.setZero(model_.variableCount());
    errors_.setZero(links);
    rawR_.assign(static_cast<std::size_t>(links), Matrix3::Identity());
    targetR_ = rawR_;
    omegaRaw_.assign(static_cast<std::size_t>(links), Vector3::Zero());
    omegaStar_ = omegaRaw_;
    targetValid_.assign(static_cast<std::size_t>(links), 0);
    invalidTargets_ = links;  // nothing set yet
    keepWithinLimits();
  }

  Status storeTarget(int link, bool valid, const Quaternion& I_q_H,
                     const Vector3& I_omega_H) noexcept {
    const std::size_t i = static_cast<std::size_t>(link);
    if (valid != static_cast<bool>(targetValid_[i])) invalidTargets_ += valid ? -1 : 1;
    targetValid_[i] = valid;
    if (!valid) return Status::InvalidTarget;
    // DESIGN §2.1: I_R*_R = I_R_H · H_R_R, with the human's world turned into the robot's; ω* =
    // I_ω_H (a constant right factor keeps world ω), turned the same way.
    // A fixed base also takes the person's turning out (LinkMap::turnSegment). left_ folds
    // turn · world_R_human (one product per frame, not per link). The three factors are
    // composed as quaternions (two products of 16 multiplications, one conversion), not matrices.
    // (left_ is the identity for a floating base fed from a z-up world, as Xsens MVN's is.)
    rawR_[i] = ((leftIsIdentity_ ? I_q_H : leftQ_ * I_q_H) * links_[i].H_q_B).toRotationMatrix();
    const double speed2 = I_omega_H.squaredNorm(), maxSpeed = options_.maxAngularVelocity;
    const double scale = speed2 > maxSpeed * maxSpeed ? maxSpeed / std::sqrt(speed2) : 1.0;
    // turn · (W ω − ω_turn) = left ω − ω_turn: the turn is about z, which it keeps.
    omegaRaw_[i] = left_ * (scale * I_omega_H) - turnRate_;
    if (headingIsIdentity_) {
      targetR_[i] = rawR_[i];
      omegaStar_[i] = omegaRaw_[i];
    } else {
      targetR_[i] = heading_ * rawR_[i];
      omegaStar_[i] = heading_ * omegaRaw_[i];
    }
    return Status::Ok;
  }

  /// Fixed base with a turn segment: the yaw that holds that segment's heading at the reference,
  /// and the segment's rate of turning (both in the robot's world). Unchanged when the segment
  /// is missing, invalid or points straight up or down.
  void updateTurn(const HumanFrame& frame) noexcept {
    const int seg = map_.turnSegment;
    if (model_.floatingBase() || seg < 0 || seg >= frame.segmentCount()) return;
    const Quaternion& q = frame.orientations[seg];
    const double norm = q.norm();
    if (!std::isfinite(norm) || std::abs(norm - 1.0) > 0.1) return;
    const Vector3 x = world_R_human_ * (Quaternion(q.coeffs() / norm) * Vector3::UnitX());
    if (std::hypot(x.x(), x.y()) < 1e-3) return;
    const Matrix3 turn =
        axisAngle(Vector3::UnitZ(), map_.turnReferenceYaw - std::atan2(x.y(), x.x()));
    setLeft(turn * world_R_human_);
    turnRate_.setZero();
    if (seg < static_cast<int>(frame.angularVelocities.size()) &&
        frame.angularVelocities[seg].allFinite())
      turnRate_.z() = (world_R_human_ * frame.angularVelocities[seg]).z();
  }

  /// left_ and its quaternion (what storeTarget composes with), always set together.
  void setLeft(const Matrix3& left) noexcept {
    left_ = left;
    leftQ_ = Quaternion(left).normalized();
    leftIsIdentity_ = left == Matrix3::Identity();
  }

  std::string firstInvalidTarget() const {
    for (int i = 0; i < linkCount(); ++i)
      if (!targetValid_[i])
        return "segment '" + map_.segments[links_[i].segment] + "' of robot link '" +
               map_.links[i].robotLink + "'";
    return "base position segment";
  }

  int headingLink() const {
    if (map_.headingLink >= 0) return map_.headingLink;
    for (int i = 0; i < linkCount(); ++i)
      if (links_[i].body == 0) return i;
    return -1;
  }

  void alignHeading() {
    const int h = headingLink();
    if (h < 0) return;
    forwardKinematics(model_, data_, base_, s_);
    if (model_.floatingBase()) {
      // The base takes the orientation that puts link h on its target.
      const Matrix3 base_R_body = base_.R.transpose() * bodyOrientation(h);
      base_.R = orthonormalize(rawR_[h] * base_R_body.transpose());
      if (options_.basePosition.enabled && haveBasePositionTarget_) base_.p = basePositionTarget_;
    } else {
      // The rotation about z closest to R_robot · R*ᵀ turns the human onto the robot.
      const Matrix3 d = bodyOrientation(h) * rawR_[h].transpose();
      heading_ = axisAngle(Vector3::UnitZ(), std::atan2(d(1, 0) - d(0, 1), d(0, 0) + d(1, 1)));
      headingIsIdentity_ = false;
      for (std::size_t i = 0; i < links_.size(); ++i) {
        targetR_[i] = heading_ * rawR_[i];
        omegaStar_[i] = heading_ * omegaRaw_[i];
      }
    }
  }

  /// The largest change of a coordinate since (previous_, base): max |Δs| (rad or m), and for a
  /// floating base its position and rotation-matrix entries; 0 without joints.
  double movedSince(const Pose& base) const {
    double change = (s_ - previous_).lpNorm<Eigen::Infinity>();
    if (model_.floatingBase())
      change = std::max({change, (base_.p - base.p).cwiseAbs().maxCoeff(),
                         (base_.R - base.R).cwiseAbs().maxCoeff()});
    return change;
  }

  /// World orientation of the body that carries mapped link `link` (what targetR_ holds the
  /// target of).
  Matrix3 bodyOrientation(int link) const { return data_.oMb[links_[link].body].R; }

  /// Σ w_i K_i P(R*_i, R_i) (+ ½ w K ‖p* − p‖² with base position tracking) at the current
  /// posture, K the gains of a step over dt: the function whose stationary points are the
  /// step's fixed points, Σ w_i K_i J_iᵀ E_i = 0 (lie/rotation_error.hpp); 0 for an error map
  /// without a potential.
  double potential(double dt) noexcept {
    if constexpr (RotationErrorWithPotential<ErrorMap>) {
      forwardKinematics<KinematicsScope::Rotations>(model_, data_, base_, s_);
      const double maxGain = 1.0 / dt;
      double sum = 0.0;
      for (int i = 0; i < linkCount(); ++i) {
        const ResolvedLink& link = links_[i];
        if (link.weight != 0.0)
          sum += link.weight * std::min(link.gain, maxGain) *
                 ErrorMap::potential(targetR_[i], bodyOrientation(i));
      }
      const BasePositionTracking& bp = options_.basePosition;
      if (bp.enabled && haveBasePositionTarget_)
        sum += 0.5 * bp.weight * std::min(bp.gain, maxGain) *
               (basePositionTarget_ - base_.p).squaredNorm();
      return sum;
    } else {
      return 0.0;
    }
  }

  /// H = Σ w Jᵀ J + Λ², g = −Σ w Jᵀ y, with the tree's structure (DESIGN §3): the angular
  /// Jacobian column of joint a is its world axis a_a for every link below it, so
  ///   H_ab = W_b (a_a · a_b)  for a an ancestor of b (or a = b),   g_a = −a_a · Y_a,
  /// where W_b and Y_b sum w_i and w_i y_i over the mapped links in the subtree of body b. One
  /// backward pass builds W and Y; H then costs one dot product per (joint, ancestor) pair,
  /// instead of one per pair of columns of every link.
  void buildCost(double dt) noexcept {
    if (useTree_) {
      buildTreeCost(dt);
      return;
    }
    Eigen::MatrixXd& H = problem_.H;
    Eigen::VectorXd& g = problem_.g;
    // Without a column shared by two joints (mimic), every entry of H's pattern is written once
    // below and the rest stays zero from set-up: no clearing of all n² entries each tick (iCub:
    // 1 444 for about 500 written).
    if (!costWritesOnce_) H.setZero();
    g.setZero();
    addLinkTargets(dt, subtreeWeight_, subtreeTarget_);
    for (int b = model_.bodyCount() - 1; b > 0; --b) {
      const int parent = model_.body(b).parent;
      subtreeWeight_[parent] += subtreeWeight_[b];
      subtreeTarget_.col(parent) += subtreeTarget_.col(b);
    }
    // The joints' axes, scaled by their mimic multipliers where any differs from 1.
    if (!unitMultipliers_)
      for (const CostJoint& joint : costJoints_)
        scaledAxis_[joint.body] = model_.body(joint.body).multiplier * data_.axis[joint.body];
    const std::vector<Vector3>& axes = unitMultipliers_ ? data_.axis : scaledAxis_;
    const int base = model_.baseDofs();
    H.diagonal().head(base).setConstant(options_.baseRegularization);
    H.diagonal().tail(model_.variableCount()).setConstant(options_.regularization);
    if (costWritesOnce_)
      addJointCost</*assign=*/true>(axes, H, g);
    else
      addJointCost</*assign=*/false>(axes, H, g);
    if (model_.floatingBase())
      for (int k = 0; k < 3; ++k) {
        H(3 + k, 3 + k) += subtreeWeight_[0];
        g[3 + k] -= subtreeTarget_(k, 0);
      }
    const BasePositionTracking& bp = options_.basePosition;
    if (bp.enabled && haveBasePositionTarget_) {
      const Vector3 y = baseVelocityAsked(dt);
      for (int k = 0; k < 3; ++k) {
        H(k, k) += bp.weight;
        g[k] -= bp.weight * y[k];
      }
    }
  }

  /// y of the base position term, the velocity it asks of the base's translation (ṗ_B = v_B,
  /// world-aligned, the first three columns of ν): K (p* − p) + c ṗ*, as a link's y.
  Vector3 baseVelocityAsked(double dt) const noexcept {
    const double maxGain = 1.0 / dt;
    const double K = std::min(options_.basePosition.gain, maxGain);
    const bool end = options_.timing == TargetTiming::EndOfStep;
    const double c = options_.feedForward * (end ? feedForwardShare(K, maxGain, dt) : 1.0);
    return K * (basePositionTarget_ - base_.p) + c * baseVelocityTarget_;
  }

  /// W_b = Σ w_i and Y_b = Σ w_i y_i, y_i = K_i E_i + c ω*_i, over the links on each body b
  /// (DESIGN §2.3: the velocity each link asks of its body).
  void addLinkTargets(double dt, Eigen::VectorXd& W, Eigen::Matrix3Xd& Y) noexcept {
    W.setZero();
    Y.setZero();
    const double maxGain = 1.0 / dt;
    const bool end = options_.timing == TargetTiming::EndOfStep;
    for (int i = 0; i < linkCount(); ++i) {
      const ResolvedLink& link = links_[i];
      if (link.weight == 0.0 || link.depth > activeDepth_) continue;
      Vector3 E = ErrorMap::error(targetR_[i], bodyOrientation(i));
      if (errorClip_ < std::numeric_limits<double>::infinity()) {  // initialize() only
        const double norm = E.norm();
        if (norm > errorClip_) E *= errorClip_ / norm;
      }
      const double K = std::min(link.gain, maxGain);
      const double c = options_.feedForward * (end ? feedForwardShare(K, maxGain, dt) : 1.0);
      W[link.body] += link.weight;
      Y.col(link.body) += link.weight * (K * E + c * omegaStar_[i]);
    }
  }

  /// buildCost for the tree solver: the same cost as H and g, stated per body (tree_problem.hpp).
  void buildTreeCost(double dt) noexcept {
    addLinkTargets(dt, tree_.weight, tree_.target);
    for (const CostJoint& joint : costJoints_) {
      const int b = joint.body;
      tree_.axis[b] = unitMultipliers_ ? data_.axis[b] : model_.body(b).multiplier * data_.axis[b];
    }
    if (!model_.floatingBase()) return;
    const BasePositionTracking& bp = options_.basePosition;
    for (int k = 0; k < 3; ++k) {
      tree_.diagonal[k] = options_.baseRegularization;
      tree_.linear[k] = 0.0;
    }
    if (bp.enabled && haveBasePositionTarget_) {
      const Vector3 y = baseVelocityAsked(dt);
      for (int k = 0; k < 3; ++k) {
        tree_.diagonal[k] += bp.weight;
        tree_.linear[k] = -bp.weight * y[k];
      }
    }
  }

  /// The joints' part of buildCost, on H with its diagonal set. `assign`: each off-diagonal
  /// entry is written once (costWritesOnce_), so it is set, not added to, including a zero for a
  /// joint with no weighted link below it (W = 0).
  template <bool assign>
  void addJointCost(const std::vector<Vector3>& axes, Eigen::MatrixXd& H,
                    Eigen::VectorXd& g) noexcept {
    const bool floating = model_.floatingBase();
    const auto put = [](double& entry, double value) {
      if constexpr (assign)
        entry = value;
      else
        entry += value;
    };
    for (const CostJoint& joint : costJoints_) {
      const int b = joint.body;
      const double W = subtreeWeight_[b];
      const int cb = joint.column;
      const Vector3& ab = axes[b];
      g[cb] -= ab.dot(subtreeTarget_.col(b));
      H(cb, cb) += W * ab.squaredNorm();
      for (int k = joint.ancestorsBegin; k < joint.ancestorsEnd; ++k) {
        const CostAncestor& ancestor = costAncestors_[k];
        const double h = W * ab.dot(axes[ancestor.body]);
        put(H(ancestor.column, cb), h);
        put(H(cb, ancestor.column), h);
      }
      if (floating)  // the base's angular columns are e_k for every link
        for (int k = 0; k < 3; ++k) {
          put(H(3 + k, cb), W * ab[k]);
          put(H(cb, 3 + k), W * ab[k]);
        }
    }
  }

  /// 1 − K dt, the feed-forward's share with end-of-step targets: exactly 0 at the deadbeat cap
  /// K = 1/dt, where (1/dt)·dt may round to 1 − ε and leave ε ω* in y; with a huge dt that ε,
  /// integrated over dt, would be a huge rotation of the base.
  static double feedForwardShare(double K, double maxGain, double dt) noexcept {
    return K >= maxGain ? 0.0 : 1.0 - K * dt;
  }

  // Orientation targets read rotations only; body positions are computed for the constraints
  // that read them.
  static constexpr KinematicsScope kKinematics = (readsBodyPositions<Constraints>() || ...)
                                                     ? KinematicsScope::Poses
                                                     : KinematicsScope::Rotations;

  Status substep(double dt) noexcept {
    forwardKinematics<kKinematics>(model_, data_, base_, s_);
    buildCost(dt);
    applyConstraints(dt);
    if (useTree_) {
      tree_.lower = problem_.lower;  // sized at set-up: no allocation
      tree_.upper = problem_.upper;
      qpStatus_ = treeBackend_.solve(tree_, solution_);
    } else {
      qpStatus_ = backend_.solve(problem_, solution_);
    }
    // Rows that cannot all hold (or an iteration limit: cycling at a degenerate vertex of the
    // rows): the constraints are taken back in priority order, the first in Constraints...
    // first, each in the strongest form that stays feasible with the ones before it: obeyed;
    // else held — its equality rows at zero velocity, its rows that ask for motion (b < 0: get
    // back inside at some speed) at "no further out" (b = 0), which ν = 0 satisfies; else
    // dropped. A stance foot whose drift correction the joint limits cannot follow thus stays
    // where it is instead of sliding, and a CoM that cannot be brought back over the feet goes
    // no further out, while a later row that contradicts an earlier one gives way to it. The
    // bounds (joint limits) are never relaxed. apply() writes every row afresh next tick.
    // (The tree solver's problems have no rows: nothing to relax.)
    const std::uint32_t relaxed = unsolved() && !useTree_ ? relaxConstraints() : 0;
    relaxed_ |= relaxed;
    Status status = relaxed != 0 ? Status::ConstraintsInfeasible : Status::Ok;
    switch (qpStatus_) {
      case QpStatus::Optimal:
        break;
      case QpStatus::Infeasible:  // not reached with the relaxation above; kept for safety
        status = Status::ConstraintsInfeasible;
        break;
      case QpStatus::IterationLimit:
        // Even on the bounds alone: the iterate is not a solution, and a free variable (the
        // base's) may be anywhere; keep the posture instead.
        nu_.setZero();
        return Status::IterationLimit;
      default:
        return Status::SolverFailure;
    }
    if (!solution_.x.allFinite()) return Status::SolverFailure;
    nu_ = solution_.x;
    integrate(dt);
    return status;
  }

  bool unsolved() const noexcept {
    return qpStatus_ == QpStatus::Infeasible || qpStatus_ == QpStatus::IterationLimit;
  }

  /// The fallback of substep() for rows that cannot all hold; returns the constraints held or
  /// dropped (bit k: the k-th of Constraints...) and leaves the solution of the final problem.
  std::uint32_t relaxConstraints() noexcept {
    rowsBackup_.A = problem_.A;  // sized at set-up: no allocation
    rowsBackup_.b = problem_.b;
    rowsBackup_.C = problem_.C;
    rowsBackup_.d = problem_.d;
    problem_.A.setZero();
    problem_.b.setZero();
    problem_.C.setZero();
    problem_.d.setZero();
    std::uint32_t relaxed = 0;
    bool solved = false;
    for (int c = 0; c < kConstraintCount; ++c) {
      const RowBlock& k = rowBlocks_[c];
      if (k.count == 0 && k.equalityCount == 0) continue;
      auto A = problem_.A.middleRows(k.first, k.count);
      auto b = problem_.b.segment(k.first, k.count);
      auto C = problem_.C.middleRows(k.equalityFirst, k.equalityCount);
      auto d = problem_.d.segment(k.equalityFirst, k.equalityCount);
      A = rowsBackup_.A.middleRows(k.first, k.count);  // obeyed
      b = rowsBackup_.b.segment(k.first, k.count);
      C = rowsBackup_.C.middleRows(k.equalityFirst, k.equalityCount);
      d = rowsBackup_.d.segment(k.equalityFirst, k.equalityCount);
      qpStatus_ = backend_.solve(problem_, solution_);
      if (!unsolved()) {
        solved = true;
        continue;
      }
      relaxed |= 1u << c;
      if (!d.isZero(0.0) || (b.array() < 0.0).any()) {  // held
        d.setZero();
        b = b.cwiseMax(0.0);
        qpStatus_ = backend_.solve(problem_, solution_);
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
    if (!solved) qpStatus_ = backend_.solve(problem_, solution_);
    return relaxed;
  }

  void applyConstraints(double dt) noexcept {
    problem_.lower.setConstant(-std::numeric_limits<double>::infinity());
    problem_.upper.setConstant(std::numeric_limits<double>::infinity());
    const ConstraintContext context{model_, data_, base_, s_, dt};
    int k = 0;
    const auto applyOne = [&](auto& c) {
      const RowBlock& block = rowBlocks_[k++];
      if constexpr (WritesEqualityRows<std::remove_cvref_t<decltype(c)>>)
        c.apply(context, problem_, block.first, block.equalityFirst);
      else
        c.apply(context, problem_, block.first);
    };
    std::apply([&](auto&... c) { (applyOne(c), ...); }, constraints_);
    // The base's linear velocity with no base position target and no rows (which could involve
    // it): its block of H is λ_B I, coupled to nothing, with g = 0 there, so its optimum is 0.
    // Fixed at 0 it leaves the QP's free set: three columns fewer to factor and solve for, the
    // same solution.
    if constexpr (!((Constraints::needsRows || WritesEqualityRows<Constraints>) || ...))
      if (model_.floatingBase() && !(options_.basePosition.enabled && haveBasePositionTarget_))
        for (int k = 0; k < 3; ++k)
          if (problem_.lower[k] <= 0.0 && problem_.upper[k] >= 0.0) {
            problem_.lower[k] = 0.0;
            problem_.upper[k] = 0.0;
          }
  }

  void integrate(double dt) noexcept {
    s_ += dt * nu_.tail(model_.variableCount());
    keepWithinLimits();
    if (model_.floatingBase()) {
      base_.p += dt * nu_.head<3>();
      base_.R = orthonormalize(exp(dt * nu_.segment<3>(3)) * base_.R);
    }
  }

  /// The model's limits, then every constraint's own projection (position limits).
  void keepWithinLimits() noexcept {
    for (int i = 0; i < model_.variableCount(); ++i) {
      const JointLimits& l = model_.variable(i).limits;
      s_[i] = std::min(std::max(s_[i], l.lower), l.upper);
    }
    std::apply(
        [&](const auto&... c) {
          (
              [&] {
                if constexpr (requires { c.project(s_); }) c.project(s_);
              }(),
              ...);
        },
        constraints_);
  }

  Status hold(Status status) noexcept {
    nu_.setZero();
    status_ = status;
    return status;
  }

  Model model_;
  Data data_;
  LinkMap map_;
  Options options_;
  std::tuple<Constraints...> constraints_;
  Backend backend_;
  TreeQpProblem tree_;  // the QP on the tree when useTree_ (Options::treeSolver)
  TreeActiveSet treeBackend_;
  bool useTree_ = false;
  QpProblem problem_;
  QpSolution solution_;
  QpStatus qpStatus_ = QpStatus::Optimal;
  static constexpr int kConstraintCount = static_cast<int>(sizeof...(Constraints));
  static_assert(kConstraintCount <= 32, "at most 32 constraint types (relaxedConstraints bits)");
  struct RowBlock {
    int first = 0, count = 0;                  // inequality rows of A
    int equalityFirst = 0, equalityCount = 0;  // equality rows of C
  };
  std::array<RowBlock, kConstraintCount> rowBlocks_{};
  struct {
    Eigen::MatrixXd A, C;
    Eigen::VectorXd b, d;
  } rowsBackup_;  // the rows as the constraints wrote them, while relaxConstraints() works
  std::uint32_t relaxed_ = 0;
  Status status_ = Status::Ok;

  std::vector<ResolvedLink> links_;
  std::vector<CostJoint> costJoints_;
  std::vector<CostAncestor> costAncestors_;
  std::vector<Vector3> scaledAxis_;  // multiplier · world axis of each revolute joint's body
  bool costWritesOnce_ = true;       // no two revolute joints share a column (buildCost)
  bool unitMultipliers_ = true;      // every revolute joint's multiplier is 1: scaledAxis_ unused
  Eigen::VectorXd s_, previous_, nu_, meanNu_, settled_, settleStep_, errors_;
  Pose base_;
  Matrix3 heading_ = Matrix3::Identity();
  Matrix3 world_R_human_ = Matrix3::Identity();  // LinkMap::robotWorld_R_humanWorld
  Matrix3 left_ =
      Matrix3::Identity();  // fixed base: the person's turning, undone, · world_R_human_
  Quaternion leftQ_ = Quaternion::Identity();  // left_
  bool leftIsIdentity_ = true;                 // left_ == I exactly: no product
  bool headingIsIdentity_ = true;
  Vector3 turnRate_ = Vector3::Zero();
  std::vector<Matrix3> rawR_, targetR_;  // of the links' bodies: I_R_H · H_R_B; heading_ · that
  std::vector<Vector3> omegaRaw_, omegaStar_;
  std::vector<char> targetValid_;
  int invalidTargets_ = 0;
  Vector3 basePositionTarget_ = Vector3::Zero(), baseVelocityTarget_ = Vector3::Zero();
  bool haveBasePositionTarget_ = false;
  int initializationIterations_ = 0, settleIterations_ = 0;
  // initialize() caps each link's error: far from the solution, the full errors of distal
  // links (up to π, wrapping at π) would dominate the least squares and lead Gauss–Newton into
  // a wrong branch; capped, every link pulls with bounded strength, as in a trust region.
  double errorClip_ = std::numeric_limits<double>::infinity();
  int activeDepth_ = std::numeric_limits<int>::max(), maxDepth_ = 0;
  Eigen::VectorXd subtreeWeight_;   // W_b: Σ w_i over the mapped links below body b
  Eigen::Matrix3Xd subtreeTarget_;  // Y_b: Σ w_i y_i over the same links
};

/// The common case: geodesic error, the active-set QP, joint position and velocity limits.
using DefaultRetargeter = Retargeter<LogMap, ActiveSet, JointPositionLimits, JointVelocityLimits>;

}  // namespace retarget
