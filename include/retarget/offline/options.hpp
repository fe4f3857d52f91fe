#pragma once
// What the offline loop (offline/retarget_motion.hpp) adds to the plain retargeting, and what
// it reports.

#include <limits>
#include <vector>

#include "retarget/lie/so3.hpp"

namespace retarget {

/// What the offline loop adds to the plain retargeting (all off by default, but the recovery
/// from jumps).
struct OfflineOptions {
  bool contacts = false;  // FootContact: stance feet neither slide nor sink; swing feet above
  bool balance = false;   // CenterOfMassSupport: CoM over the stance feet
  double smooth = 0.0;    // s: MinimumJerk horizon on the written joints (0: off)
  // With balance: the CoM starts moving to the remaining foot this long (s) before the
  // person's lift-off, and moves at most this fast (m/s) to a support it is outside of.
  double preview = 0.3;
  double transferSpeed = 0.5;
  // With contacts: steps per second at least (substeps with interpolated targets), since the
  // linearised contact drifts by O(dt²) per step: at 120 Hz a stance foot slipped 3–14 mm on
  // CMU clips, at 480 Hz 0.2–1.3 mm.
  double contactRate = 480.0;
  // rad per frame: the smoothing filter's spike rejection (with smooth > 0 only)
  double maxJump = std::numeric_limits<double>::infinity();
  // The floating base follows the person's pelvis (the mapping's base segment), its travel
  // scaled by the robot's leg length over the person's (thigh + shank, from the links mapped
  // to UpperLeg, LowerLeg and Foot): without it the base only moves as the constraints push it,
  // and a walking person's robot walks on the spot.
  bool basePosition = false;
  double basePositionWeight = 1.0;
  // Every frame solved to convergence on its targets (Retargeter::settle): the posture of least
  // error nearest the stream, not the one the robot's velocity limits let it reach in a frame
  // interval. For a dataset of best-fitting postures; the written motion may then be faster
  // than the robot can move (RetargetingSummary::velocityExceeded counts the frames).
  bool converge = false;
  // Recovery from discontinuities: on a frame where a mapped segment turns more than
  // `jumpAngle` (rad) from the frame before (a near-180° turn, a dropout released,
  // concatenated takes: no person turns 60° in a frame interval), the frame is also solved
  // afresh, from the neutral posture with the heading re-aligned (Retargeter::restart), and
  // that solution is kept when its error potential is below `recoveryGain` times the
  // streamed one's. The written motion then jumps as the person's did.
  bool recoverJumps = true;
  double jumpAngle = 60.0 * kPi / 180;
  double recoveryGain = 0.8;
};

struct RetargetingSummary {
  std::vector<double> errorSum, errorMax;  // per mapped link, rad (sum over frames, max)
  std::vector<long> limitContacts;         // per joint: frames spent on a limit
  std::vector<double> stepMicros;          // wall time of each setTargets + step
  long frames = 0, notOk = 0;              // frames written; steps whose status was not Ok
  double meanError(int link) const { return frames ? errorSum[link] / double(frames) : 0.0; }
  double meanOverLinks() const {
    double m = 0;
    for (std::size_t i = 0; i < errorSum.size(); ++i) m += meanError(int(i));
    return errorSum.empty() ? 0.0 : m / double(errorSum.size());
  }
  // Physical plausibility of the output (when the mapping file names the feet), measured from
  // the written postures whatever the options: frames whose CoM projects inside the stance
  // soles' hull (of the frames with a foot in stance), the largest slip of a stance foot within
  // one stance phase (m), the deepest sole corner below the ground (m).
  bool feet = false;
  long supportedFrames = 0, comInside = 0;
  double worstSlip = 0, worstPenetration = 0;
  long spikes = 0;  // joint references limited by the smoothing filter's spike rejection
  // With balance: lift-offs the robot delayed until its CoM was over the other feet, those
  // that lifted after the longest hold anyway, and the longest delay (s).
  long delayedLiftOffs = 0, forcedLiftOffs = 0;
  double longestHold = 0;
  double baseScale = 0;  // with base position tracking: the leg-length ratio used (else 0)
  // Frames whose written joints moved faster than a joint velocity limit (the constraint's,
  // overrides included) since the frame before: 0 unless `converge` (or smoothing) lets them.
  long velocityExceeded = 0;
  // With converge: settle iterations over all frames, and frames whose settle reached its cap.
  long settleIterations = 0, unsettled = 0;
  // Frames (indices into the motion) where a jump was detected, and those where the fresh
  // solution was kept (recoverJumps).
  std::vector<long> jumpFrames, recoveredFrames;
};

}  // namespace retarget
