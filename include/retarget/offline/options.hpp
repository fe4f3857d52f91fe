#pragma once
// What the offline loop (offline/retarget_motion.hpp) adds to the plain retargeting, and what
// it reports.

#include <limits>
#include <vector>

#include "retarget/constraints/support_polygon.hpp"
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
  // With balance: the last s of a flight of the person (no foot down) counted as stance on the
  // feet they land on (offline/feet_schedule.hpp, FlightBridge): a robot does not jump, and its
  // landing foot comes down while the person is still in the air.
  double flightBridge = 0.2;
  // With contacts: steps per second at least (substeps with interpolated targets), since the
  // linearised contact drifts by O(dt²) per step. FootContact compensates the drift each step
  // repeats; what is left where the motion changes at a frame made a stance sole's corners
  // jitter along 6.0 mm of ground on CMU 05_14_daz onto Atlas at 480 Hz, 0.7 mm at 960.
  double contactRate = 960.0;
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
  // streamed one's. The written motion then jumps as the person's did. The base's segment
  // (the pelvis) has its own threshold, `baseJumpAngle`: the whole body turned at once
  // (10_02_daz's first frame is its rest pose, 38° from the next) leaves the feet anchored at
  // the old heading and the legs twisted by as much. No shared CMU clip turns the pelvis by
  // more than 10° between two of its other frames.
  bool recoverJumps = true;
  // Each foot's calibration turned so that the robot's sole is level, on average, over the
  // frames the person's foot bears weight (offline/foot_levelling.hpp): a rest pose need not
  // hold the feet as they stand. With contacts or balance only: without them the floating base
  // is not held to the ground, and the feet follow the person's as calibrated.
  bool levelFeet = true;
  // LimbOrder: the hands and the feet kept on their sides (1 cm apart at least) on the frames
  // where the person's are (on by default; --no-limb-order).
  bool limbOrder = true;
  // With balance: a stance foot alone on the ground pivots when the person turns on theirs (or
  // in the air) beyond what the hip takes up (offline/contact_schedule.hpp); off (--no-pivot),
  // the feet never turn on the ground and only the steps to turn follow the person's heading.
  bool pivots = true;
  double jumpAngle = 60.0 * kPi / 180;
  double baseJumpAngle = 20.0 * kPi / 180;
  double recoveryGain = 0.8;
};

/// What happened on one frame of the offline loop, for an onFrame that takes it.
struct FrameEvents {
  bool jump = false;       // a jump was detected on this frame (recoverJumps)
  bool recovered = false;  // ... and the frame solved afresh was taken: the output jumps here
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
  // With balance: touchdowns held back while the landing foot was across the other where the
  // person's feet are on their sides (it parts in the air first), and steps taken to part feet
  // held down across each other.
  long delayedTouchdowns = 0, partingSteps = 0;
  // With balance: steps taken to turn a foot the person turned on the ground, pivots, and
  // flights of the person bridged on the foot they land on (FlightBridge), and the frames
  // (indices into the motion) bridged.
  long turnSteps = 0, pivots = 0, bridgedFlights = 0;
  std::vector<long> bridgedFrames;
  double baseScale = 0;  // with base position tracking: the leg-length ratio used (else 0)
  // Frames whose written joints moved faster than a joint velocity limit (the constraint's,
  // overrides included) since the frame before: 0 unless `converge` (or smoothing) lets them.
  // A frame solved afresh (recoveredFrames) is a marked discontinuity and not counted.
  long velocityExceeded = 0;
  // With converge: settle iterations over all frames, and frames whose settle reached its cap.
  long settleIterations = 0, unsettled = 0;
  // Frames (indices into the motion) where a jump was detected, and those where the fresh
  // solution was kept (recoverJumps).
  std::vector<long> jumpFrames, recoveredFrames;
  // Per foot of the mapping file (levelFeet): the turn given to its link's calibration (rad;
  // 0: left as calibrated) and the frames of weight it was measured over.
  std::vector<double> footLevelling;
  std::vector<long> footLevellingFrames;
  // ... and how far off level those frames held it (rad; beyond kMaxLevelling it is not turned)
  std::vector<double> footOffLevel;
  // Per foot of the mapping file: the axis its sole may rest on an edge about (the ankle cannot
  // turn it; None: held flat).
  std::vector<SoleFreeAxis> soleFreeAxes;
};

}  // namespace retarget
