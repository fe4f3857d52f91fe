#pragma once
// One tick of the Retargeter as data: what goes in (a human frame, dt) and what comes out
// (joints, velocities, base, statuses), so that a host logs or replays a tick by copying one
// struct. Retargeter::tick(input) is setTargets(input.frame) then step(input.dt);
// Retargeter::output() is the TickOutput of the last tick, Retargeter::qpProblem() its QP.

#include <Eigen/Core>
#include <cstdint>

#include "retarget/model/pose.hpp"
#include "retarget/qp/problem.hpp"
#include "retarget/qp/tree_or_dense.hpp"
#include "retarget/qp/tree_problem.hpp"
#include "retarget/retargeting/human_frame.hpp"
#include "retarget/retargeting/status.hpp"

namespace retarget {

struct TickInput {
  HumanFrame frame;  // the targets: each mapped link reads its segment
  double dt = 0.0;   // s, the caller's (never a clock, so that runs replay exactly)
};

struct TickOutput {
  Eigen::VectorXd joints;    // s, in model.variables() order
  Eigen::VectorXd velocity;  // ν = (v_B, ω_B, ṡ) of the last step (ṡ alone for a fixed base)
  Pose base;                 // the floating base's pose (the identity for a fixed base)
  Status status = Status::Ok;
  /// Bit k: the k-th constraint type's rows were relaxed in the last step (they could not all
  /// hold with the others: Status::ConstraintsInfeasible); 0 when none.
  std::uint32_t relaxedConstraints = 0;
  QpStatus qpStatus = QpStatus::Optimal;

  /// ṡ, the joints' part of velocity.
  auto jointVelocities() const { return velocity.tail(joints.size()); }
};

/// The QP of a Retargeter's step, in the form its path solves (fixed when it is built).
struct StepProblem {
  QpPath path = QpPath::Dense;
  QpProblem dense;     // bounds and rows always; H and g on the dense path
  TreeQpProblem tree;  // the cost per body, on the tree path (its bounds are dense's)

  /// The step's QP as H, g, bounds and rows whichever path solved it (allocates: for
  /// inspection and tests).
  QpProblem assembled() const {
    if (path == QpPath::Dense) return dense;
    QpProblem p = tree.toDense();
    p.lower = dense.lower;
    p.upper = dense.upper;
    return p;
  }
};

}  // namespace retarget
