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
#include "retarget/constraints/sole_free_axis.hpp"
#include "retarget/io/mapping.hpp"
#include "retarget/io/motion.hpp"
#include "retarget/offline/options.hpp"
#include "retarget/offline/stance_detector.hpp"
#include "retarget/retargeting/retargeter.hpp"

namespace retarget {

template <class ErrorMap>
using OfflineRetargeter = Retargeter<ErrorMap, TreeOrDense<ActiveSet>, JointPositionLimits,
                                     JointVelocityLimits, FootContact, CenterOfMassSupport>;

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
  FootContact contact;
  CenterOfMassSupport support;

  OfflineFeet(const Model& model, const MappingFile& file, const Motion& motion,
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

/// The file's joint overrides on the retargeter's constraints: a common velocity limit, then
/// per joint position and velocity limits. Throws naming the file and line of an unknown joint.
template <class R>
void applyJointOverrides(R& rt, const Model& model, const MappingFile& file) {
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
