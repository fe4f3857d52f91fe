#pragma once
// Initialisation of a Retargeter on a first frame (Retargeter::initialize): the frame's targets,
// the heading aligned, then the step iterated on these targets, held still, until the posture
// stops moving. An algorithm over the retargeter's state whose parameters come in a struct;
// nothing of it stays behind in the state but the posture it reached.

#include <limits>

#include "retarget/core/error.hpp"
#include "retarget/retargeting/detail/retargeter_core.hpp"

namespace retarget::detail {

struct InitializationParameters {
  bool alignHeading = true;
  int iterations = 300;      // static steps per stage at most
  double tolerance = 1e-11;  // the last stage ends when max |Δs| (rad or m) falls below this
  double errorCap = 0.3;     // rad, each link's error while the stages add links

  static InitializationParameters from(const RetargeterOptions& o) {
    return {o.alignHeading, o.initializationIterations, o.initializationTolerance,
            o.initializationErrorCap};
  }
};

struct IterationResult {
  Status status = Status::Ok;
  int iterations = 0;
};

/// Throws if the frame's targets are bad.
template <class Core>
IterationResult initialize(Core& core, const HumanFrame& frame, const InitializationParameters& p) {
  if (core.targets.setTargets(frame, core.options) != Status::Ok)
    throw Error(
        "Retargeter::initialize: the first frame is missing segments or holds a "
        "non-finite or non-unit orientation (" +
        core.targets.firstInvalidTarget() + ")");
  if (p.alignHeading) core.alignHeading();
  core.targets.clearAngularVelocities();
  const Vector3 velocityTarget = core.targets.baseVelocityTarget();
  core.targets.setBaseVelocityTarget(Vector3::Zero());
  IterationResult result;
  // Each link's error capped: far from the solution, the full errors of distal links (up to π,
  // wrapping at π) would dominate the least squares and lead Gauss–Newton into a wrong branch;
  // capped, every link pulls with bounded strength, as in a trust region.
  StepShaping shaping{core.options.feedForward, p.errorCap, 0};
  // Root to leaves: stage d weights only the links with at most d mapped ancestors, so each
  // joint is settled from its own link once its parents are right. All at once, the errors of
  // distal links (which wrap at π) can drive a proximal joint the wrong way onto its limit,
  // a local minimum the step cannot leave.
  // A last stage (maxDepth + 1) lifts the error cap, so that the posture converges to the
  // minimum of the error itself even where some errors stay large (postures beyond limits).
  const int maxDepth = core.targets.maxDepth();
  for (int stage = 0; stage <= maxDepth + 1 && !isFailure(result.status); ++stage) {
    shaping.maxDepth = stage;
    const bool last = stage == maxDepth + 1;
    if (last) shaping.errorCap = std::numeric_limits<double>::infinity();
    const double tolerance = last ? p.tolerance : 1e-6;
    for (int it = 0; it < p.iterations; ++it) {
      core.previous = core.out.joints;
      const Pose previousBase = core.out.base;
      // dt only scales ν here; 1 s lets velocity limits pass big moves
      result.status = core.advance(1.0, shaping);
      ++result.iterations;
      if (isFailure(result.status)) break;
      if (!(core.movedSince(core.previous, previousBase) > tolerance)) break;
    }
  }
  core.targets.setTargets(frame, core.options);  // restores the angular velocities
  core.targets.setBaseVelocityTarget(velocityTarget);
  core.out.velocity.setZero();
  return result;
}

}  // namespace retarget::detail
