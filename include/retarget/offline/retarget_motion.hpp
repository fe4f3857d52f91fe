#pragma once
// Retargeting a whole recording offline: the loop the `retarget` command runs, as a library
// call, so that tools and tests share it. The mapping file's overrides (joint limits, a common
// velocity limit, regularisation) are applied, the first frame initialises, then every frame
// is stepped (optionally in substeps at a higher rate, targets interpolated by slerp, and
// optionally settled to convergence: OfflineOptions::converge) and handed to `onFrame(frame,
// basePose, jointPositions)`, or to `onFrame(frame, basePose, jointPositions, linkErrors)` (rad per
// mapped link) if it takes four.
//
// The pieces, each in its own header of offline/: the retargeter's set-up from the file
// (retargeter_setup.hpp), the person's and the robot's feet (feet_schedule.hpp), one frame's
// steps (frame_stepper.hpp), the figures measured from the output (motion_metrics.hpp).

#include <type_traits>

#include "retarget/filters/minimum_jerk.hpp"
#include "retarget/offline/feet_schedule.hpp"
#include "retarget/offline/frame_stepper.hpp"
#include "retarget/offline/motion_metrics.hpp"
#include "retarget/offline/options.hpp"
#include "retarget/offline/retargeter_setup.hpp"

namespace retarget {

template <class ErrorMap, class OnFrame>
RetargetingSummary retargetMotion(const Model& model, const MappingFile& file, const LinkMap& map,
                                  const Motion& motion, double rate, OnFrame&& onFrame,
                                  const OfflineOptions& offline = {}) {
  if (motion.frames.empty()) throw Error(motion.source + ": the motion has no frame");
  RetargetingSummary sum;
  const RetargeterOptions options =
      offlineRetargeterOptions(model, file, motion, offline, sum.baseScale);
  const OfflineFeet feet(model, file, motion, offline);
  OfflineRetargeter<ErrorMap> rt(model, map, options, JointPositionLimits(model),
                                 JointVelocityLimits(model), feet.contact, feet.support);
  applyJointOverrides(rt, model, file);
  rt.initialize(motion.frames.front());
  placeOnGround(rt, model, feet.soles, offline.basePosition);

  const PersonStance person =
      personStance(motion, file, feet.segments, feet.count(), offline.preview);
  RobotFeet robotFeet(person, feet.count(), offline.balance);
  Data data(model);  // the posture before each frame, for the schedule
  const double stepRate = offline.contacts ? std::max(rate, offline.contactRate) : rate;
  FrameStepper stepper(motion.frames.front());
  const bool smoothing = offline.smooth > 0;
  MinimumJerk smoother(model, smoothing ? offline.smooth : 1.0, offline.maxJump);
  MotionMetrics metrics(model, feet.soles, rt.linkCount(), sum);
  sum.stepMicros.reserve(motion.frames.size());

  for (std::size_t k = 0; k < motion.frames.size(); ++k) {
    const HumanFrame& frame = motion.frames[k];
    const double interval = k > 0 ? frame.time - motion.frames[k - 1].time : 0.0;
    if (k > 0) {
      robotFeet.update(k, model, data, rt.basePose(), rt.jointPositions(), feet.soles, interval);
      robotFeet.applyTo(rt, k);
      stepper.step(rt, motion.frames[k - 1], frame, FrameStepper::substepsAt(interval, stepRate),
                   offline.converge, sum);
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
                                      const Eigen::VectorXd&, const Eigen::VectorXd&>)
      onFrame(frame, rt.basePose(), written, error);
    else
      onFrame(frame, rt.basePose(), written);
    ++sum.frames;
  }
  sum.delayedLiftOffs = robotFeet.schedule().delayedLiftOffs();
  sum.forcedLiftOffs = robotFeet.schedule().forcedLiftOffs();
  sum.longestHold = robotFeet.schedule().longestHold();
  return sum;
}

}  // namespace retarget
