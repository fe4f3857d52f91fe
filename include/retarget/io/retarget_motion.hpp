#pragma once
// Retargeting a whole recording offline: the loop the `retarget` command runs, as a library
// call, so that tools and tests share it. The mapping file's overrides (joint limits, a common
// velocity limit, regularisation) are applied, the first frame initialises, then every frame
// is stepped (optionally in substeps at a higher rate, targets interpolated by slerp, and
// optionally settled to convergence: OfflineOptions::converge) and handed to `onFrame(frame,
// basePose, jointPositions)`, or to `onFrame(frame, basePose, jointPositions, linkErrors)` (rad per
// mapped link) if it takes four.

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <limits>
#include <type_traits>
#include <vector>

#include "retarget/constraints/center_of_mass_support.hpp"
#include "retarget/constraints/foot_contact.hpp"
#include "retarget/filters/minimum_jerk.hpp"
#include "retarget/io/mapping.hpp"
#include "retarget/io/motion.hpp"
#include "retarget/kinematics/center_of_mass.hpp"
#include "retarget/retargeting/contact_schedule.hpp"
#include "retarget/retargeting/retargeter.hpp"
#include "retarget/retargeting/stance_detector.hpp"

namespace retarget {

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
};

/// What the offline loop adds to the plain retargeting (all off by default).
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
};

/// Leg length (thigh + shank) of the robot (origins of the links the mapping gives UpperLeg,
/// LowerLeg and Foot, at the neutral posture) over the person's (those segments' positions in
/// the first frame), summed over the sides the mapping has; throws naming the file when none.
inline double legLengthRatio(const Model& model, const MappingFile& file, const Motion& motion) {
  Data data(model);
  forwardKinematics(model, data, Pose{}, Eigen::VectorXd::Zero(model.variableCount()));
  const HumanFrame& first = motion.frames.front();
  double human = 0, robot = 0;
  int sides = 0;
  for (const char* side : {"Left", "Right"}) {
    std::array<int, 3> segment{}, frame{};
    bool found = true;
    const char* parts[] = {"UpperLeg", "LowerLeg", "Foot"};
    for (std::size_t j = 0; j < 3; ++j) {
      const std::string name = std::string(side) + parts[j];
      segment[j] = motion.findSegment(name);
      frame[j] = -1;
      for (const MappingFile::Link& link : file.links)
        if (link.human == name) frame[j] = model.findFrame(link.robot);
      found = found && segment[j] >= 0 && frame[j] >= 0;
    }
    if (!found) continue;
    for (std::size_t j = 0; j < 2; ++j) {
      human +=
          (first.positions[std::size_t(segment[j])] - first.positions[std::size_t(segment[j + 1])])
              .norm();
      robot += (updateFramePlacement(model, data, frame[j]).p -
                updateFramePlacement(model, data, frame[j + 1]).p)
                   .norm();
    }
    ++sides;
  }
  if (sides == 0 || !(human > 0) || !(robot > 0) || !std::isfinite(robot / human))
    throw Error(file.source +
                ": --base-position scales the pelvis by the leg lengths: map a leg's UpperLeg, "
                "LowerLeg and Foot segments (and the motion must have them)");
  return robot / human;
}

template <class ErrorMap, class OnFrame>
RetargetingSummary retargetMotion(const Model& model, const MappingFile& file, const LinkMap& map,
                                  const Motion& motion, double rate, OnFrame&& onFrame,
                                  const OfflineOptions& offline = {}) {
  if (motion.frames.empty()) throw Error(motion.source + ": the motion has no frame");
  RetargeterOptions options;
  if (file.regularization) options.regularization = *file.regularization;
  double baseScale = 0;
  if (offline.basePosition) {
    if (!model.floatingBase() || file.baseLink < 0)
      throw Error(file.source + ": --base-position needs a floating base and a 'base' entry");
    const std::string& segment = file.links[std::size_t(file.baseLink)].human;
    const int pelvis = motion.findSegment(segment);
    if (pelvis < 0)
      throw Error(file.source + ": the motion has no segment '" + segment + "' for the base");
    baseScale = legLengthRatio(model, file, motion);
    options.basePosition.enabled = true;
    options.basePosition.segment = pelvis;
    options.basePosition.scale = baseScale;
    options.basePosition.weight = offline.basePositionWeight;
  }
  // The feet, for the constraints (when asked for) and for the measurements (always).
  if ((offline.contacts || offline.balance) && file.feet.empty())
    throw Error(file.source + ": --contacts and --balance need the feet (a 'feet' entry)");
  FootContact contact(model);
  CenterOfMassSupport support(model);
  std::array<int, StanceDetector::kMaxFeet> footSegments{-1, -1, -1, -1};
  std::vector<Sole> soles;
  for (std::size_t i = 0; i < file.feet.size(); ++i) {
    const MappingFile::Foot& f = file.feet[i];
    const std::string at = file.source + ":" + std::to_string(f.line) + ": feet." + f.side;
    const int frame = model.findFrame(f.frame);
    if (frame < 0) throw Error(at + ": robot '" + model.name() + "' has no link '" + f.frame + "'");
    soles.push_back(Sole::make(frame, f.frame, f.length, f.width, f.offset, at));
    footSegments[i] = motion.findSegment(f.human);
    if (footSegments[i] < 0)
      throw Error(at + ": the motion has no segment '" + f.human + "' (set 'human')");
    if (offline.contacts) contact.addFoot(f.frame, f.length, f.width, f.offset);
    if (offline.balance) support.addFoot(f.frame, f.length, f.width, f.offset);
  }
  if (offline.balance) support.setReturnSpeed(offline.transferSpeed);
  Retargeter<ErrorMap, ActiveSet, JointPositionLimits, JointVelocityLimits, FootContact,
             CenterOfMassSupport>
      rt(model, map, options, JointPositionLimits(model), JointVelocityLimits(model), contact,
         support);
  if (file.jointVelocityLimit)
    rt.template constraint<JointVelocityLimits>().setAll(*file.jointVelocityLimit);
  for (const auto& [joint, o] : file.joints) {
    const int v = model.findVariable(joint);
    if (v < 0)
      throw Error(file.source + ":" + std::to_string(o.line) + ": robot '" + model.name() +
                  "' has no independent joint '" + joint + "'");
    const JointLimits& l = model.variable(v).limits;
    if (o.lower || o.upper)
      rt.template constraint<JointPositionLimits>().setLimits(joint, o.lower.value_or(l.lower),
                                                              o.upper.value_or(l.upper));
    if (o.velocity) rt.template constraint<JointVelocityLimits>().setLimit(joint, *o.velocity);
  }
  rt.initialize(motion.frames.front());

  const int feet = static_cast<int>(file.feet.size());
  Data data(model);
  // The ground is z = 0 of the output world, with the lowest sole on it at the first frame.
  if (feet > 0 && model.floatingBase()) {
    forwardKinematics(model, data, rt.basePose(), rt.jointPositions());
    double lowest = std::numeric_limits<double>::infinity();
    for (const Sole& sole : soles)
      lowest = std::min(lowest, sole.lowestCorner(sole.pose(model, data)));
    Pose base = rt.basePose();
    base.p.z() -= lowest;
    rt.setConfiguration(base, rt.jointPositions());
    if (offline.basePosition) rt.setBasePositionOffset(Vector3(0, 0, -lowest));
  }
  // Stance of the person's feet, for the whole take first (the preview looks ahead): MVNX
  // contacts when the file has them, else height (above the lower foot) and speed.
  using FeetFlags = std::array<bool, StanceDetector::kMaxFeet>;
  std::vector<FeetFlags> person(motion.frames.size(), FeetFlags{true, true, true, true});
  {
    StanceDetector detector(footSegments, feet);
    const bool mvnxContacts = !motion.footContacts.empty() && feet == 2;
    for (std::size_t k = 1; k < motion.frames.size(); ++k) {
      detector.update(motion.frames[k], motion.frames[k].time - motion.frames[k - 1].time);
      for (int i = 0; i < feet; ++i) {
        bool stance = detector.stance(i);
        if (mvnxContacts) {
          const auto& c = motion.footContacts[k];  // LeftHeel, LeftToe, RightHeel, RightToe
          const bool left = file.feet[std::size_t(i)].side == "left";
          stance = left ? (c[0] || c[1]) : (c[2] || c[3]);
        }
        person[k][std::size_t(i)] = stance;
      }
    }
  }
  // liftingSoon[k][i]: foot i bears weight at frame k and lifts within the preview.
  std::vector<FeetFlags> liftingSoon(motion.frames.size(), FeetFlags{});
  for (int i = 0; i < feet; ++i) {
    double nextLiftOff = std::numeric_limits<double>::infinity();
    for (std::size_t k = motion.frames.size(); k-- > 0;) {
      const bool stance = person[k][std::size_t(i)];
      if (!stance) nextLiftOff = motion.frames[k].time;
      liftingSoon[k][std::size_t(i)] =
          stance && nextLiftOff - motion.frames[k].time <= offline.preview;
    }
  }
  // The robot's feet: with balance, a lift-off waits for the weight (ContactSchedule); else the
  // person's schedule as it is.
  ContactSchedule schedule(feet);
  const bool scheduled = offline.balance && feet > 0;
  // What the measurements and the CoM count as a foot on the ground: with the schedule, a foot
  // in contact whose sole is down (a landing foot is not yet support) ...
  auto stanceAt = [&](std::size_t k, int foot) {
    return scheduled ? schedule.onGround(foot) : person[k][std::size_t(foot)];
  };
  // ... while FootContact holds every foot in contact, landing ones too.
  auto contactAt = [&](std::size_t k, int foot) {
    return scheduled ? schedule.contact(foot) : person[k][std::size_t(foot)];
  };
  constexpr double kGrounded = 0.002;  // m: a sole whose lowest corner is this low is down
  std::array<ContactSchedule::Corners, ContactSchedule::kMaxFeet> soleCorners{};
  const double stepRate = offline.contacts ? std::max(rate, offline.contactRate) : rate;

  const bool smoothing = offline.smooth > 0;
  MinimumJerk smoother(model, smoothing ? offline.smooth : 1.0, offline.maxJump);
  Eigen::VectorXd written, previousWritten;

  RetargetingSummary sum;
  sum.feet = feet > 0;
  sum.baseScale = baseScale;
  const int links = rt.linkCount();
  sum.errorSum.assign(links, 0.0);
  sum.errorMax.assign(links, 0.0);
  sum.limitContacts.assign(model.variableCount(), 0);
  sum.stepMicros.reserve(motion.frames.size());
  std::vector<char> wasStance(std::size_t(feet), 0);
  std::vector<Vector3> touchdown(std::size_t(feet), Vector3::Zero());
  HumanFrame between = motion.frames.front();
  for (std::size_t k = 0; k < motion.frames.size(); ++k) {
    const HumanFrame& frame = motion.frames[k];
    if (k > 0) {
      const HumanFrame& previous = motion.frames[k - 1];
      const double interval = frame.time - previous.time;
      if (scheduled) {
        forwardKinematics(model, data, rt.basePose(), rt.jointPositions());
        const Vector3 com = centerOfMass(model, data);
        FeetFlags grounded{};
        for (int i = 0; i < feet; ++i) {
          const Sole& foot = soles[std::size_t(i)];
          const Pose sole = foot.pose(model, data);
          for (int c = 0; c < 4; ++c)
            soleCorners[std::size_t(i)][std::size_t(c)] = foot.corner(sole, c).head<2>();
          grounded[std::size_t(i)] = foot.lowestCorner(sole) < kGrounded;
        }
        schedule.update(person[k].data(), liftingSoon[k].data(), com.head<2>(), soleCorners.data(),
                        interval, grounded.data());
      }
      for (int i = 0; i < feet; ++i) {
        const bool stance = stanceAt(k, i);
        rt.template constraint<FootContact>().setStance(i, contactAt(k, i));
        rt.template constraint<CenterOfMassSupport>().setStance(
            i, scheduled ? schedule.support(i) : stance);
        rt.template constraint<CenterOfMassSupport>().setContact(i, stance);
      }
      const int substeps = stepRate > 0 ? std::max(1, int(std::lround(interval * stepRate))) : 1;
      for (int j = 1; j <= substeps; ++j) {
        const HumanFrame* target = &frame;
        if (substeps > 1 && j < substeps) {
          const double a = double(j) / substeps;
          for (int i = 0; i < frame.segmentCount(); ++i) {
            between.orientations[i] = previous.orientations[i].slerp(a, frame.orientations[i]);
            between.angularVelocities[i] =
                (1 - a) * previous.angularVelocities[i] + a * frame.angularVelocities[i];
            between.positions[i] = (1 - a) * previous.positions[i] + a * frame.positions[i];
          }
          target = &between;
        }
        const auto start = std::chrono::steady_clock::now();
        rt.setTargets(*target);
        Status status = rt.step(interval / substeps);
        if (offline.converge && j == substeps) {  // after the frame's own step(s)
          status = rt.settle(interval / substeps);
          sum.settleIterations += rt.settleIterations();
          sum.unsettled += rt.settleIterations() >= rt.options().settleIterations;
        }
        sum.stepMicros.push_back(
            std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - start)
                .count());
        sum.notOk += status != Status::Ok;
      }
      if (smoothing) {
        smoother.update(rt.jointPositions(), interval);
        sum.spikes += smoother.spikes();
      }
    } else if (smoothing) {
      smoother.reset(rt.jointPositions());
    }
    const Eigen::VectorXd& error = rt.trackingErrors();
    for (int i = 0; i < links; ++i) {
      sum.errorSum[i] += error[i];
      sum.errorMax[i] = std::max(sum.errorMax[i], error[i]);
    }
    if (k > 0) previousWritten = written;
    written = smoothing ? smoother.position() : rt.jointPositions();
    const Eigen::VectorXd& s = written;
    if (k > 0) {
      const Eigen::VectorXd& limit = rt.template constraint<JointVelocityLimits>().limits();
      const double interval = frame.time - motion.frames[k - 1].time;
      bool exceeded = false;
      for (int v = 0; v < model.variableCount(); ++v)
        exceeded = exceeded ||
                   std::abs(s[v] - previousWritten[v]) > limit[v] * interval * (1 + 1e-9) + 1e-12;
      sum.velocityExceeded += exceeded;
    }
    for (int v = 0; v < model.variableCount(); ++v) {
      const JointLimits& l = model.variable(v).limits;
      const double margin = 1e-9 * (1 + std::abs(s[v]));
      sum.limitContacts[v] += s[v] <= l.lower + margin || s[v] >= l.upper - margin;
    }
    if (feet > 0) {  // the measurements, from the written posture
      forwardKinematics(model, data, rt.basePose(), s);
      const Vector3 com = centerOfMass(model, data);
      std::array<Eigen::Vector2d, 4 * StanceDetector::kMaxFeet> corners;
      std::array<Eigen::Vector2d, 4 * StanceDetector::kMaxFeet + 1> hull;
      int n = 0;
      for (int i = 0; i < feet; ++i) {
        const Sole& foot = soles[std::size_t(i)];
        const Pose sole = foot.pose(model, data);
        sum.worstPenetration = std::max(sum.worstPenetration, -foot.lowestCorner(sole));
        const bool stance = k > 0 ? stanceAt(k, i) : true;
        if (stance) {
          if (!wasStance[std::size_t(i)]) touchdown[std::size_t(i)] = sole.p;
          sum.worstSlip =
              std::max(sum.worstSlip, std::hypot(sole.p.x() - touchdown[std::size_t(i)].x(),
                                                 sole.p.y() - touchdown[std::size_t(i)].y()));
          for (int c = 0; c < 4; ++c) {
            const Vector3 q = foot.corner(sole, c);
            corners[std::size_t(n++)] = Eigen::Vector2d(q.x(), q.y());
          }
        }
        wasStance[std::size_t(i)] = stance;
      }
      if (n > 0) {
        ++sum.supportedFrames;
        const int size = convexHull(corners.data(), n, hull.data());
        sum.comInside += insideHull(hull.data(), size, Eigen::Vector2d(com.x(), com.y()));
      }
    }
    if constexpr (std::is_invocable_v<OnFrame&, const HumanFrame&, const Pose&,
                                      const Eigen::VectorXd&, const Eigen::VectorXd&>)
      onFrame(frame, rt.basePose(), s, error);
    else
      onFrame(frame, rt.basePose(), s);
    ++sum.frames;
  }
  sum.delayedLiftOffs = schedule.delayedLiftOffs();
  sum.forcedLiftOffs = schedule.forcedLiftOffs();
  sum.longestHold = schedule.longestHold();
  return sum;
}

}  // namespace retarget
