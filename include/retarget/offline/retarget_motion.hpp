#pragma once
// Retargeting a whole recording offline: the loop the `retarget` command runs, as a library
// call, so that tools and tests share it. The mapping file's overrides (joint limits, a common
// velocity limit, regularisation) are applied, the first frame initialises, then every frame
// is stepped (optionally in substeps at a higher rate, targets interpolated by slerp, and
// optionally settled to convergence: OfflineOptions::converge) and handed to `onFrame(frame,
// basePose, jointPositions)`, or to `onFrame(frame, basePose, jointPositions, linkErrors)` (rad per
// mapped link) if it takes four, and with the frame's FrameEvents if it takes five.
//
// The pieces, each in its own header of offline/: the retargeter's set-up from the file
// (retargeter_setup.hpp), the person's and the robot's feet (feet_schedule.hpp), one frame's
// steps (frame_stepper.hpp), the figures measured from the output (motion_metrics.hpp).

#include <type_traits>

#include "retarget/filters/minimum_jerk.hpp"
#include "retarget/offline/feet_schedule.hpp"
#include "retarget/offline/foot_levelling.hpp"
#include "retarget/offline/frame_stepper.hpp"
#include "retarget/offline/jump_recovery.hpp"
#include "retarget/offline/motion_metrics.hpp"
#include "retarget/offline/options.hpp"
#include "retarget/offline/retargeter_setup.hpp"

namespace retarget {

/// The motion's first frame interval (its frame rate's when it has one frame).
inline double firstInterval(const Motion& motion) {
  if (motion.frames.size() > 1) return motion.frames[1].time - motion.frames[0].time;
  return motion.frameRate > 0 ? 1.0 / motion.frameRate : 1.0 / 120.0;
}

template <class ErrorMap, class OnFrame>
RetargetingSummary retargetMotion(const Model& model, const MappingFile& file, const LinkMap& map,
                                  const Motion& motion, double rate, OnFrame&& onFrame,
                                  const OfflineOptions& offline = {}) {
  if (motion.frames.empty()) throw Error(motion.source + ": the motion has no frame");
  RetargetingSummary sum;
  const RetargeterOptions options =
      offlineRetargeterOptions(model, file, motion, offline, sum.baseScale);
  const OfflineFeet feet(model, file, map, motion, offline);
  for (const Sole& sole : feet.soles) sum.soleFreeAxes.push_back(sole.free);
  const int baseSegment =
      file.baseLink >= 0 ? motion.findSegment(file.links[std::size_t(file.baseLink)].human) : -1;
  FlightBridge bridge;
  if (offline.balance) bridge.window = offline.flightBridge;
  bridge.baseSegment = baseSegment;
  const PersonStance person =
      personStance(motion, file, feet.segments, feet.count(), offline.preview, bridge);
  LinkMap levelled = map;
  if (offline.levelFeet && (offline.contacts || offline.balance))
    for (const FootLevelling& l : levelFeet(levelled, model, file, motion, feet.soles, person)) {
      sum.footLevelling.push_back(l.angle);
      sum.footLevellingFrames.push_back(l.frames);
      sum.footOffLevel.push_back(l.offLevel);
    }
  const OfflineLimbs limbs(model, levelled, motion, offline);
  OfflineRetargeter<ErrorMap> rt(model, levelled, options, JointPositionLimits(model),
                                 JointVelocityLimits(model), feet.contact, feet.support,
                                 limbs.order);
  applyJointOverrides(rt, model, file);
  limbs.applyTo(rt, 0, false);
  rt.initialize(motion.frames.front());
  placeOnGround(rt, model, feet.soles, offline.basePosition);
  // The first frame solved with the feet free too, taken when clearly better: anchored at the
  // neutral posture, the feet can hold the initialisation away from a turned first frame.
  if ((offline.contacts || offline.balance) &&
      recoverFromJump(rt, motion.frames.front(), offline.recoveryGain,
                      [](auto& r) { releaseFeet(r); })) {
    placeOnGround(rt, model, feet.soles, offline.basePosition);
    reanchorFeet(rt);
  }
  // The first frame written as the constraints hold it: the feet put down level.
  if (offline.contacts) putFeetDown(rt, motion.frames.front(), firstInterval(motion));

  ContactScheduleOptions scheduleOptions;
  scheduleOptions.pivots = offline.pivots;
  // With contacts alone too, so that a person's flight (a jump, or a walk's double support taken
  // for one) does not lift every robot foot: with none held, the swing feet's clearance rows push
  // the floating base up (robots hovered 0.1-0.2 m up on 14-78 % of the CMU clips' frames).
  scheduleOptions.waitForWeight = offline.balance;
  RobotFeet robotFeet(person, feet.count(), offline.contacts || offline.balance, scheduleOptions);
  Data data(model);  // the posture before each frame, for the schedule
  const double stepRate = offline.contacts ? std::max(rate, offline.contactRate) : rate;
  FrameStepper stepper(motion.frames.front());
  const bool smoothing = offline.smooth > 0;
  MinimumJerk smoother(model, smoothing ? offline.smooth : 1.0, offline.maxJump);
  MotionMetrics metrics(model, feet.soles, rt.linkCount(), sum);
  sum.stepMicros.reserve(motion.frames.size());

  for (std::size_t k = 0; k < motion.frames.size(); ++k) {
    const HumanFrame& frame = motion.frames[k];
    FrameEvents events;
    const double interval = k > 0 ? frame.time - motion.frames[k - 1].time : 0.0;
    if (k > 0) {
      robotFeet.update(k, rt, data, feet.soles, feet.links, interval, limbs.feetOutOfOrder(rt, k));
      robotFeet.applyTo(rt, k);
      limbs.applyTo(rt, k, offline.contacts && bothFeetDown(rt.template constraint<FootContact>()));
      stepper.step(rt, motion.frames[k - 1], frame, FrameStepper::substepsAt(interval, stepRate),
                   offline.converge, sum);
      if (offline.recoverJumps &&
          (largestSegmentTurn(map, motion.frames[k - 1], frame) > offline.jumpAngle ||
           segmentTurn(baseSegment, motion.frames[k - 1], frame) > offline.baseJumpAngle)) {
        sum.jumpFrames.push_back(long(k));
        events.jump = true;
        // Solved afresh with the feet free; taken, it stands on the ground, each stance foot
        // anchored anew where it is.
        if (recoverFromJump(rt, frame, offline.recoveryGain, [](auto& r) { releaseFeet(r); })) {
          sum.recoveredFrames.push_back(long(k));
          events.recovered = true;
          metrics.solvedAfresh();
          if (offline.contacts) placeOnGround(rt, model, feet.soles, false);
          reanchorFeet(rt);
          // The constraints then hold on this very frame: the feet put down level.
          if (offline.contacts) putFeetDown(rt, frame, interval);
        }
      }
      if (smoothing) {
        smoother.update(rt.jointPositions(), interval);
        sum.spikes += smoother.spikes();
      }
    } else if (smoothing) {
      smoother.reset(rt.jointPositions());
    }
    const Eigen::VectorXd& error = rt.trackingErrors();
    const Eigen::VectorXd& written = smoothing ? smoother.position() : rt.jointPositions();
    metrics.observe(k, rt.basePose(), written, error,
                    rt.template constraint<JointVelocityLimits>().limits(), interval, robotFeet);
    if constexpr (std::is_invocable_v<OnFrame&, const HumanFrame&, const Pose&,
                                      const Eigen::VectorXd&, const Eigen::VectorXd&,
                                      const FrameEvents&>)
      onFrame(frame, rt.basePose(), written, error, events);
    else if constexpr (std::is_invocable_v<OnFrame&, const HumanFrame&, const Pose&,
                                           const Eigen::VectorXd&, const Eigen::VectorXd&>)
      onFrame(frame, rt.basePose(), written, error);
    else
      onFrame(frame, rt.basePose(), written);
    ++sum.frames;
  }
  sum.delayedLiftOffs = robotFeet.schedule().delayedLiftOffs();
  sum.forcedLiftOffs = robotFeet.schedule().forcedLiftOffs();
  sum.delayedTouchdowns = robotFeet.schedule().delayedTouchdowns();
  sum.longestHold = robotFeet.schedule().longestHold();
  sum.turnSteps = robotFeet.schedule().turnSteps();
  sum.partingSteps = robotFeet.schedule().partingSteps();
  sum.pivots = robotFeet.schedule().pivots();
  sum.bridgedFlights = person.bridgedFlights;
  for (std::size_t k = 0; k < person.stance.size(); ++k)
    if (person.scheduled[k] != person.stance[k]) sum.bridgedFrames.push_back(long(k));
  return sum;
}

}  // namespace retarget
