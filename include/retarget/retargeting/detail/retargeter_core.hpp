#pragma once
// The Retargeter's state and the mechanics of one step (the public class, retargeter.hpp, is
// its interface; initialize.hpp and settle.hpp are algorithms over it). One step: forward
// kinematics, the cost (cost_assembly.hpp), the constraints' bounds and rows
// (constraint_rows.hpp), the QP on the tree or dense, the fallback when rows cannot all hold,
// and the integration. Set-up may throw and allocates; a step is noexcept and allocates nothing.

#include <Eigen/Core>
#include <algorithm>
#include <concepts>
#include <cstdint>
#include <string>
#include <tuple>
#include <vector>

#include "retarget/constraints/constraint.hpp"
#include "retarget/kinematics/forward_kinematics.hpp"
#include "retarget/lie/rotation_error.hpp"
#include "retarget/lie/so3.hpp"
#include "retarget/qp/backend.hpp"
#include "retarget/qp/tree_or_dense.hpp"
#include "retarget/retargeting/detail/constraint_rows.hpp"
#include "retarget/retargeting/detail/cost_assembly.hpp"
#include "retarget/retargeting/detail/target_intake.hpp"
#include "retarget/retargeting/link_map.hpp"
#include "retarget/retargeting/options.hpp"
#include "retarget/retargeting/status.hpp"
#include "retarget/retargeting/tick.hpp"

namespace retarget::detail {

template <RotationError ErrorMap, QpBackend Backend, RetargetingConstraint... Constraints>
struct RetargeterCore {
  /// Every constraint built from the model.
  RetargeterCore(Model m, LinkMap lm, const RetargeterOptions& o)
      : model(std::move(m)),
        data(model),
        map(std::move(lm)),
        options(o),
        constraints(Constraints(model)...) {
    setUp();
  }
  /// Configured constraints.
  RetargeterCore(Model m, LinkMap lm, const RetargeterOptions& o, Constraints... c)
      : model(std::move(m)),
        data(model),
        map(std::move(lm)),
        options(o),
        constraints(std::move(c)...) {
    setUp();
  }

  Model model;
  Data data;
  LinkMap map;
  RetargeterOptions options;
  std::tuple<Constraints...> constraints;
  Backend backend;
  TargetIntake targets;
  CostAssembly<ErrorMap> cost;
  ConstraintRows<Constraints...> rows;
  StepProblem qp;
  QpSolution solution;
  TickOutput out;
  Eigen::VectorXd previous, meanVelocity;  // workspaces (sized at set-up)

  // Orientation targets read rotations only; body positions are computed for the constraints
  // that read them.
  static constexpr KinematicsScope kKinematics = (readsBodyPositions<Constraints>() || ...)
                                                     ? KinematicsScope::Poses
                                                     : KinematicsScope::Rotations;

  /// The shaping of a plain step: every link, full errors, the options' feed-forward.
  StepShaping plainShaping() const { return {options.feedForward}; }

  /// step(dt) with the given shaping (the public step passes plainShaping()).
  Status advance(double dt, const StepShaping& shaping) noexcept {
    out.relaxedConstraints = 0;
    if (!(dt > 0.0) || !std::isfinite(dt)) return hold(Status::InvalidTimeStep);
    if (!targets.allValid()) return hold(Status::InvalidTarget);
    if (!rows.layoutHolds(constraints)) return hold(Status::InvalidConstraints);
    // Substeps: the same targets, dt split evenly; each substep re-linearises, so a large
    // error converges further within the tick (velocity and position limits hold per
    // substep, hence over the tick). ν reports the mean velocity over the tick.
    const int substeps = options.substeps;
    const double h = dt / substeps;
    Status status = Status::Ok;
    for (int k = 0; k < substeps; ++k) {
      const Status s = substep(h, shaping);
      if (s == Status::SolverFailure) return hold(s);
      if (s != Status::Ok) status = s;
      if (substeps > 1) {
        if (k == 0)
          meanVelocity = out.velocity;
        else
          meanVelocity += out.velocity;
      }
    }
    if (substeps > 1) out.velocity = meanVelocity / substeps;
    out.status = status;
    return status;
  }

  Status hold(Status status) noexcept {
    out.velocity.setZero();
    out.status = status;
    return status;
  }

  /// The largest change of a coordinate since (joints, base): max |Δs| (rad or m), and for a
  /// floating base its position and rotation-matrix entries; 0 without joints.
  double movedSince(const Eigen::VectorXd& joints, const Pose& base) const {
    double change = (out.joints - joints).template lpNorm<Eigen::Infinity>();
    if (model.floatingBase())
      change = std::max({change, (out.base.p - base.p).cwiseAbs().maxCoeff(),
                         (out.base.R - base.R).cwiseAbs().maxCoeff()});
    return change;
  }

  /// World orientation of the body that carries mapped link `link`.
  const Matrix3& bodyOrientation(int link) const { return data.oMb[targets.link(link).body].R; }

  /// The model's limits, then every constraint's own projection (position limits).
  void keepWithinLimits() noexcept {
    Eigen::VectorXd& s = out.joints;
    for (int i = 0; i < model.variableCount(); ++i) {
      const JointLimits& l = model.variable(i).limits;
      s[i] = std::min(std::max(s[i], l.lower), l.upper);
    }
    std::apply(
        [&](const auto&... c) {
          (
              [&] {
                if constexpr (requires { c.project(s); }) c.project(s);
              }(),
              ...);
        },
        constraints);
  }

  /// Aligns the heading of the robot with the person's (floating base: the base takes the
  /// orientation its mapped link asks for; fixed base: the human data are turned about the
  /// vertical).
  void alignHeading() {
    const int h = targets.headingLink();
    if (h < 0) return;
    forwardKinematics(model, data, out.base, out.joints);
    if (model.floatingBase()) {
      // The base takes the orientation that puts link h on its target.
      const Matrix3 base_R_body = out.base.R.transpose() * bodyOrientation(h);
      out.base.R = orthonormalize(targets.unalignedTarget(h) * base_R_body.transpose());
      if (options.basePosition.enabled && targets.haveBasePositionTarget())
        out.base.p = targets.basePositionTarget();
    } else {
      // The rotation about z closest to R_robot · R*ᵀ turns the human onto the robot.
      const Matrix3 d = bodyOrientation(h) * targets.unalignedTarget(h).transpose();
      targets.setHeading(
          axisAngle(Vector3::UnitZ(), std::atan2(d(1, 0) - d(0, 1), d(0, 0) + d(1, 1))));
    }
  }

 private:
  void setUp() {
    const std::string where = "Retargeter for robot '" + model.name() + "'";
    checkOptions(options, where, static_cast<int>(map.segments.size()), model.floatingBase());
    targets.setUp(model, map, where);
    const int nv = model.nv();
    rows.setUp(constraints, nv);
    QpProblem& problem = qp.dense;
    TreeQpProblem& tree = qp.tree;
    problem.resize(nv, rows.rows(), rows.equalities());
    solution.resize(nv, rows.rows(), rows.equalities());
    backend.reserve(nv, rows.rows(), rows.equalities());
    cost.setUp(model);
    bool onTree = false;
    if constexpr (TreeQpBackend<Backend>)
      onTree = rows.rows() == 0 && rows.equalities() == 0 && cost.columnsDistinct();
    qp.path = onTree ? QpPath::Tree : QpPath::Dense;
    if (onTree) {
      tree.resize(model.bodyCount(), nv);
      for (int b = 1; b < model.bodyCount(); ++b) {
        const Body& body = model.body(b);
        tree.parent[b] = body.parent;
        tree.column[b] = body.type == JointType::Prismatic ? -1 : model.column(body.variable);
      }
      tree.rootColumn = model.floatingBase() ? 3 : -1;
      tree.diagonal.head(model.baseDofs()).setConstant(options.baseRegularization);
      tree.diagonal.tail(model.variableCount()).setConstant(options.regularization);
      if constexpr (TreeQpBackend<Backend>) backend.reserve(tree);
    }
    out.joints.setZero(model.variableCount());
    previous = out.joints;
    out.velocity.setZero(nv);
    meanVelocity.setZero(nv);
    keepWithinLimits();
  }

  Status substep(double dt, const StepShaping& shaping) noexcept {
    QpProblem& problem = qp.dense;
    TreeQpProblem& tree = qp.tree;
    const bool onTree = qp.path == QpPath::Tree;
    forwardKinematics<kKinematics>(model, data, out.base, out.joints);
    const CostInputs inputs{model, data, targets, options, out.base, dt, shaping};
    if (onTree)
      cost.buildTree(inputs, tree);
    else
      cost.buildDense(inputs, problem.H, problem.g);
    const ConstraintContext context{model, data, out.base, out.joints, dt};
    rows.apply(constraints, context, problem,
               model.floatingBase() &&
                   !(options.basePosition.enabled && targets.haveBasePositionTarget()));
    QpStatus& status = out.qpStatus;
    if constexpr (TreeQpBackend<Backend>) {
      if (onTree) {
        tree.lower = problem.lower;  // sized at set-up: no allocation
        tree.upper = problem.upper;
        status = backend.solve(tree, solution);
      } else {
        status = backend.solve(problem, solution);
      }
    } else {
      status = backend.solve(problem, solution);
    }
    // Rows that cannot all hold, or an iteration limit: the constraint_rows.hpp fallback (the
    // tree path's problems have no rows: nothing to relax).
    const bool unsolved = status == QpStatus::Infeasible || status == QpStatus::IterationLimit;
    const std::uint32_t relaxed =
        unsolved && !onTree ? rows.relax(backend, problem, solution, status) : 0;
    out.relaxedConstraints |= relaxed;
    rows.notifyRelaxed(constraints, relaxed);
    Status result = relaxed != 0 ? Status::ConstraintsInfeasible : Status::Ok;
    switch (status) {
      case QpStatus::Optimal:
        break;
      case QpStatus::Infeasible:  // not reached with the relaxation above; kept for safety
        result = Status::ConstraintsInfeasible;
        break;
      case QpStatus::IterationLimit:
        // Even on the bounds alone: the iterate is not a solution, and a free variable (the
        // base's) may be anywhere; keep the posture instead.
        out.velocity.setZero();
        return Status::IterationLimit;
      default:
        return Status::SolverFailure;
    }
    if (!solution.x.allFinite()) return Status::SolverFailure;
    out.velocity = solution.x;
    integrate(dt);
    return result;
  }

  void integrate(double dt) noexcept {
    out.joints += dt * out.velocity.tail(model.variableCount());
    keepWithinLimits();
    if (model.floatingBase()) {
      out.base.p += dt * out.velocity.template head<3>();
      out.base.R = orthonormalize(exp(dt * out.velocity.template segment<3>(3)) * out.base.R);
    }
  }
};

}  // namespace retarget::detail
