#pragma once
// The retargeter of the offline loop, set up from a mapping file: its options (regularisation,
// base position tracking scaled by the leg lengths), the feet (for the constraints when asked
// for, for the measurements always), and the file's joint overrides.

#include <array>
#include <cmath>
#include <string>
#include <vector>

#include "retarget/constraints/center_of_mass_support.hpp"
#include "retarget/constraints/foot_contact.hpp"
#include "retarget/constraints/limb_order.hpp"
#include "retarget/constraints/sole_free_axis.hpp"
#include "retarget/io/mapping.hpp"
#include "retarget/io/motion.hpp"
#include "retarget/offline/options.hpp"
#include "retarget/offline/stance_detector.hpp"
#include "retarget/retargeting/retargeter.hpp"

namespace retarget {

template <class ErrorMap>
using OfflineRetargeter =
    Retargeter<ErrorMap, TreeOrDense<ActiveSet>, JointPositionLimits, JointVelocityLimits,
               FootContact, CenterOfMassSupport, LimbOrder>;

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

/// The retargeter's options from the file and the offline options; `baseScale` receives the
/// leg-length ratio with base position tracking (else 0).
inline RetargeterOptions offlineRetargeterOptions(const Model& model, const MappingFile& file,
                                                  const Motion& motion,
                                                  const OfflineOptions& offline,
                                                  double& baseScale) {
  RetargeterOptions options;
  if (file.regularization) options.regularization = *file.regularization;
  baseScale = 0;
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
  return options;
}

/// The mapping file's feet: the robot's soles (with the axis the ankle cannot turn them about,
/// soleFreeAxis), the person's foot segments, and the constraints that hold them (feet added
/// only when the offline options ask for contacts or balance).
struct OfflineFeet {
  std::vector<Sole> soles;
  std::array<int, StanceDetector::kMaxFeet> segments{-1, -1, -1, -1};
  // The mapped link that follows each foot's segment (its target heading is the sole's; -1:
  // none)
  std::array<int, StanceDetector::kMaxFeet> links{-1, -1, -1, -1};
  FootContact contact;
  CenterOfMassSupport support;

  OfflineFeet(const Model& model, const MappingFile& file, const LinkMap& map, const Motion& motion,
              const OfflineOptions& offline)
      : contact(model), support(model) {
    if ((offline.contacts || offline.balance) && file.feet.empty())
      throw Error(file.source + ": --contacts and --balance need the feet (a 'feet' entry)");
    for (std::size_t i = 0; i < file.feet.size(); ++i) {
      const MappingFile::Foot& f = file.feet[i];
      const std::string at = file.source + ":" + std::to_string(f.line) + ": feet." + f.side;
      const int frame = model.findFrame(f.frame);
      if (frame < 0)
        throw Error(at + ": robot '" + model.name() + "' has no link '" + f.frame + "'");
      soles.push_back(Sole::make(frame, f.frame, f.length, f.width, f.offset, at));
      soles.back().free = f.freeAxis == "auto"    ? soleFreeAxis(model, f.frame, f.length)
                          : f.freeAxis == "roll"  ? SoleFreeAxis::Roll
                          : f.freeAxis == "pitch" ? SoleFreeAxis::Pitch
                                                  : SoleFreeAxis::None;
      segments[i] = motion.findSegment(f.human);
      if (segments[i] < 0)
        throw Error(at + ": the motion has no segment '" + f.human + "' (set 'human')");
      if (const MappedLink* link = map.linkFollowing(f.human))
        links[i] = static_cast<int>(link - map.links.data());
      if (offline.contacts)
        contact.setFreeAxis(contact.addFoot(f.frame, f.length, f.width, f.offset),
                            soles.back().free);
      if (offline.balance)
        support.setFreeAxis(support.addFoot(f.frame, f.length, f.width, f.offset),
                            soles.back().free);
    }
    if (offline.balance) support.setReturnSpeed(offline.transferSpeed);
  }
  int count() const { return static_cast<int>(soles.size()); }
};

/// The hands and the feet kept on their sides (LimbOrder) where the person's are: the robot
/// links the map gives LeftHand / RightHand and LeftFoot / RightFoot, along the axis of those
/// it gives LeftUpperLeg / RightUpperLeg. No pair without both hips (a robot without legs), or
/// with OfflineOptions::limbOrder off. A pair is ordered on the frames where the person's ends
/// are on their sides along the person's hips, and from `kPreview` before them: a robot whose
/// ends crossed while the person's did then parts them as the person's part, not after.
struct OfflineLimbs {
  static constexpr double kPreview = 0.1;  // s
  // m: the feet's least separation without contacts, where the loop steps at the clip's rate.
  // At 1 cm, as the hands', Atlas's feet crossed by up to 3 mm on 2 frames of a jump on CMU
  // 05_06 (a step's linearisation error, the legs swinging fast; 1 frame with its hand-written
  // file); at 1.5 cm no pair of the shared robots and clips crosses, at 0.03 deg more mean
  // link error at most. With contacts (960 steps per second) 1 cm holds; 1.5 cm there left
  // NAO's draft 99 steps of 05_14_daz not Ok against 0.
  static constexpr double kFeetMargin = 0.015;
  LimbOrder order;
  // Per frame and pair: seconds until the person's ends are on their sides (0: they are; +inf:
  // not again)
  std::vector<std::array<double, LimbOrder::kMaxPairs>> untilOrdered;
  int feetPair = -1;

  OfflineLimbs(const Model& model, const LinkMap& map, const Motion& motion,
               const OfflineOptions& offline) {
    if (!offline.limbOrder) return;
    const auto link = [&](const std::string& segment) { return map.linkFollowing(segment); };
    const MappedLink *hipL = link("LeftUpperLeg"), *hipR = link("RightUpperLeg");
    if (!hipL || !hipR) return;
    hips_ = {hipL->segment, hipR->segment};
    order = LimbOrder(model, hipL->robotLink, hipR->robotLink);
    for (const std::string end : {"Hand", "Foot"}) {
      const MappedLink *l = link("Left" + end), *r = link("Right" + end);
      if (!l || !r) continue;
      const int pair =
          order.addPair(model, l->robotLink, r->robotLink,
                        end == "Foot" && !offline.contacts ? kFeetMargin : LimbOrder::kMargin);
      segments_[static_cast<std::size_t>(pair)] = {l->segment, r->segment};
      if (end == "Foot") feetPair = pair;
    }
    // The time from each frame to the next frame where the person's ends are on their sides.
    constexpr double never = std::numeric_limits<double>::infinity();
    untilOrdered.assign(motion.frames.size(), {never, never});
    for (int i = 0; i < order.pairCount(); ++i) {
      double next = never;  // time of the next frame that is ordered
      for (std::size_t k = motion.frames.size(); k-- > 0;) {
        if (personOrdered(motion.frames[k], i)) next = motion.frames[k].time;
        untilOrdered[k][std::size_t(i)] = next - motion.frames[k].time;
      }
    }
  }

  /// Whether the person's ends of a pair are on their sides along the person's hips in `frame`
  /// (not known without positions: false).
  bool personOrdered(const HumanFrame& frame, int pair) const {
    const std::vector<Vector3>& at = frame.positions;
    const auto has = [&](int segment) { return segment < static_cast<int>(at.size()); };
    const auto& ends = segments_[std::size_t(pair)];
    if (!has(hips_[0]) || !has(hips_[1]) || !has(ends[0]) || !has(ends[1])) return false;
    Vector3 lateral = at[std::size_t(hips_[0])] - at[std::size_t(hips_[1])];
    lateral.z() = 0.0;
    return (at[std::size_t(ends[0])] - at[std::size_t(ends[1])]).dot(lateral) >= 0.0;
  }

  /// Whether frame k finds the robot's feet across each other (closer than LimbOrder's margin
  /// along its hips, as the last step left them) where the person's are on their sides: a
  /// swing foot should not land there (ContactSchedule's feetCrossed), since two feet held down
  /// cannot part.
  template <class R>
  bool feetOutOfOrder(const R& rt, std::size_t k) const {
    if (feetPair < 0 || untilOrdered[k][std::size_t(feetPair)] > 0.0) return false;
    return rt.template constraint<LimbOrder>().separation(feetPair) <
           0.5 * rt.template constraint<LimbOrder>().margin(feetPair);
  }

  /// A live frame's order (no look-ahead, `retarget stream`): a pair is ordered where the
  /// person's ends are on their sides now.
  template <class R>
  void applyNow(R& rt, const HumanFrame& frame) const {
    LimbOrder& o = rt.template constraint<LimbOrder>();
    for (int i = 0; i < o.pairCount(); ++i) o.setOrdered(i, personOrdered(frame, i));
  }

  /// Frame k's order on the retargeter's LimbOrder: a pair is ordered from kPreview before the
  /// person's ends are on their sides, or earlier by the time the robot's own ends, crossed by
  /// as much as they are, take to part at LimbOrder's return speed (a robot whose feet crossed
  /// 18 cm while the person's crossed 10 did not part in time for the person's). `feetHeld`:
  /// both feet are down, held where they stand (FootContact), which no step can reorder: the
  /// feet's row would only be infeasible.
  template <class R>
  void applyTo(R& rt, std::size_t k, bool feetHeld) const {
    LimbOrder& o = rt.template constraint<LimbOrder>();
    for (int i = 0; i < o.pairCount(); ++i) {
      const double behind = std::max(0.0, o.margin(i) - o.separation(i));
      const double lead = kPreview + behind / LimbOrder::kReturnSpeed;
      o.setOrdered(i, untilOrdered[k][std::size_t(i)] <= lead && !(i == feetPair && feetHeld));
    }
  }

 private:
  std::array<int, 2> hips_{};  // the person's hip segments (left, right)
  std::array<std::array<int, 2>, LimbOrder::kMaxPairs> segments_{};  // each pair's ends'
};

/// Whether two feet or more are down, and every one of them: held flat where it stands.
inline bool bothFeetDown(const FootContact& contact) {
  if (contact.footCount() < 2) return false;
  for (int i = 0; i < contact.footCount(); ++i)
    if (contact.phase(i) != FootContact::Phase::Down) return false;
  return true;
}

/// Throws naming the file and line of a `joints:` entry the model has no independent joint for.
inline void checkJointOverrides(const Model& model, const MappingFile& file) {
  for (const auto& [joint, o] : file.joints)
    if (model.findVariable(joint) < 0)
      throw Error(file.source + ":" + std::to_string(o.line) + ": robot '" + model.name() +
                  "' has no independent joint '" + joint + "'");
}

/// The velocity limits a run enforces: the model's (JointVelocityLimits' default where it has
/// none), replaced by the file's common limit, then by its per-joint ones. The figures measure
/// joint speed against these, so that they count what the run was asked to hold.
inline JointVelocityLimits enforcedVelocityLimits(const Model& model, const MappingFile& file) {
  checkJointOverrides(model, file);
  JointVelocityLimits limits(model);
  if (file.jointVelocityLimit) limits.setAll(*file.jointVelocityLimit);
  for (const auto& [joint, o] : file.joints)
    if (o.velocity) limits.setLimit(joint, *o.velocity);
  return limits;
}

/// The file's joint overrides on the retargeter's constraints: the velocity limits of
/// enforcedVelocityLimits, and per joint position limits.
template <class R>
void applyJointOverrides(R& rt, const Model& model, const MappingFile& file) {
  rt.template constraint<JointVelocityLimits>() = enforcedVelocityLimits(model, file);
  for (const auto& [joint, o] : file.joints) {
    const JointLimits& l = model.variable(model.findVariable(joint)).limits;
    if (o.lower || o.upper)
      rt.template constraint<JointPositionLimits>().setLimits(joint, o.lower.value_or(l.lower),
                                                              o.upper.value_or(l.upper));
  }
}

/// Puts the lowest sole on z = 0 (the output world's ground) at the current posture, and moves
/// the base position target by as much.
template <class R>
void placeOnGround(R& rt, const Model& model, const std::vector<Sole>& soles, bool basePosition) {
  if (soles.empty() || !model.floatingBase()) return;
  Data data(model);
  forwardKinematics(model, data, rt.basePose(), rt.jointPositions());
  double lowest = std::numeric_limits<double>::infinity();
  for (const Sole& sole : soles)
    lowest = std::min(lowest, sole.lowestCorner(sole.pose(model, data)));
  Pose base = rt.basePose();
  base.p.z() -= lowest;
  rt.setConfiguration(base, rt.jointPositions());
  if (basePosition) rt.setBasePositionOffset(Vector3(0, 0, -lowest));
}

}  // namespace retarget
