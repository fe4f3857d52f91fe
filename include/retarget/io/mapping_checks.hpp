#pragma once
// Checks of a mapping file against its robot that catch the mistakes which otherwise pass in
// silence and only show as a worse retargeting: two mapped links on one rigid body (both then
// end degrees off), the legs hanging from the link mapped to T8 rather than from the one mapped
// to Pelvis (the two swapped), a `robot_forward` the knees contradict (the error doubles), and
// calibration joints far outside the joint limits. Errors throw; warnings are returned, each
// naming the mapping file and line. resolveMapping (io/mapping.hpp) runs them.

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "retarget/core/error.hpp"
#include "retarget/io/mapping_file.hpp"
#include "retarget/kinematics/limbs.hpp"

namespace retarget::detail {

inline std::string vectorText(const Vector3& v) {
  char text[96];
  std::snprintf(text, sizeof text, "[%.2f, %.2f, %.2f]", v.x() + 0.0, v.y() + 0.0, v.z() + 0.0);
  return text;
}

/// The mapping's links as the robot resolves them: (link entry, robot frame), for the links
/// whose segment the motion has.
struct MappingEntry {
  const MappingFile::Link* link;
  int frame;
};

/// Two mapped links on one rigid body: an error (the body can follow only one segment).
inline void checkOneLinkPerBody(const MappingFile& file, const Model& robot,
                                const std::vector<MappingEntry>& links) {
  for (std::size_t i = 0; i < links.size(); ++i)
    for (std::size_t j = 0; j < i; ++j) {
      const int a = robot.frame(links[i].frame).body, b = robot.frame(links[j].frame).body;
      if (a != b) continue;
      throw Error(file.source + ":" + std::to_string(links[i].link->line) + ": robot link '" +
                  links[i].link->robot + "' (" + links[i].link->human + ") and '" +
                  links[j].link->robot + "' (" + links[j].link->human + ", line " +
                  std::to_string(links[j].link->line) + ") are one rigid body of robot '" +
                  robot.name() + "' (body '" + robot.body(a).name +
                  "', fixed joints between them): it can follow one segment only; map one of "
                  "them, or a link a joint moves");
    }
}

/// The legs must hang from the link mapped to Pelvis: walking up from each mapped upper leg,
/// the Pelvis link comes before any link of the trunk above it (L5, L3, T12, T8). Meeting one
/// of those first is an error that names it (links of other segments between, such as a hip's
/// intermediate frames mapped one by one, are passed).
inline void checkLegsHangFromPelvis(const MappingFile& file, const Model& robot,
                                    const std::vector<MappingEntry>& links) {
  const MappingEntry* pelvis = nullptr;
  for (const MappingEntry& l : links)
    if (l.link->human == "Pelvis") pelvis = &l;
  if (!pelvis) return;
  for (const MappingEntry& leg : links) {
    if (leg.link->human != "LeftUpperLeg" && leg.link->human != "RightUpperLeg") continue;
    for (int b = robot.body(robot.frame(leg.frame).body).parent; b >= 0; b = robot.body(b).parent) {
      const MappingEntry* met = nullptr;
      for (const MappingEntry& l : links) {
        const std::string& h = l.link->human;
        const bool trunk = h == "L5" || h == "L3" || h == "T12" || h == "T8";
        if (robot.frame(l.frame).body == b && (trunk || &l == pelvis)) met = &l;
      }
      if (!met) continue;
      if (met == pelvis) break;
      throw Error(file.source + ":" + std::to_string(met->link->line) + ": the legs hang from '" +
                  met->link->robot + "', mapped to " + met->link->human + ", not from '" +
                  pelvis->link->robot + "', mapped to Pelvis (line " +
                  std::to_string(pelvis->link->line) + "): are Pelvis and " + met->link->human +
                  " swapped?");
    }
  }
}

/// Warns when `robot_forward` is more than 60° from the forward the knees imply (findLimbs:
/// a knee flexes the shank backward, so the foot moves against forward).
inline void checkForward(const MappingFile& file, const Model& robot,
                         std::vector<std::string>& warnings) {
  const Limbs limbs = findLimbs(robot);
  if (!limbs.forwardFromKnees) return;
  const Vector3& knees = limbs.forward;
  Vector3 stated = file.robotForward;
  stated.z() = 0;
  stated.normalize();
  const double angle = std::acos(std::clamp(stated.dot(knees), -1.0, 1.0));
  if (angle <= 60.0 * kPi / 180.0) return;
  warnings.push_back(file.source + ": robot_forward " + vectorText(file.robotForward) +
                     " contradicts the knees, which bend as if the robot faced " +
                     vectorText(knees) + " (" +
                     std::to_string(int(std::lround(angle * 180 / kPi))) +
                     " deg away): set robot_forward to the base link's forward axis");
}

/// Warns for each calibration joint value more than 0.6 rad (34°) outside the joint's limits: a
/// sign or unit slip (degrees for radians). A pose just past the robot's reach is left alone,
/// as NAO's T-pose (0.24 rad past) and Baxter's N-pose (0.52 rad) are: calibration only needs
/// the links' directions, not a pose the robot can take.
inline void checkCalibrationJoints(const MappingFile& file, const Model& robot,
                                   std::vector<std::string>& warnings) {
  constexpr double kSlip = 0.6;
  for (const MappingFile::CalibrationPose& pose : file.calibration)
    for (const auto& [joint, value] : pose.joints) {
      const int v = robot.findVariable(joint);
      if (v < 0) continue;  // reported as an error when the pose is used
      const JointLimits& l = robot.variable(v).limits;
      if (value >= l.lower - kSlip && value <= l.upper + kSlip) continue;
      char text[160];
      std::snprintf(text, sizeof text, "%g is outside its limits [%g, %g]", value, l.lower,
                    l.upper);
      warnings.push_back(file.source + ":" + std::to_string(pose.line) + ": calibration: joint '" +
                         joint + "' = " + text);
    }
}

}  // namespace retarget::detail
