#pragma once
// A mapping file resolved against a robot and a motion: segment names found in the motion, robot
// links checked against the model, the heading turn, and the rotations the file leaves out found
// by calibration, at the robot posture solved from the person's calibration frame
// (retargeting/calibration_posture.hpp) or at the file's listed one. The file's syntax is in
// io/mapping_file.hpp.

#include <cmath>
#include <string>
#include <vector>

#include "retarget/core/error.hpp"
#include "retarget/core/nearest_names.hpp"
#include "retarget/io/mapping_checks.hpp"
#include "retarget/io/mapping_file.hpp"
#include "retarget/io/motion.hpp"
#include "retarget/kinematics/forward_kinematics.hpp"
#include "retarget/retargeting/calibration.hpp"
#include "retarget/retargeting/calibration_posture.hpp"
#include "retarget/retargeting/link_map.hpp"

namespace retarget {

/// Renames a motion's segments by the mapping's `skeleton:` profile (the file's joint name →
/// the segment name the links use); a motion read with the reader's canonical names off
/// (BvhOptions::canonicalNames) takes it best, since the profile names the file's joints. A
/// joint the motion lacks, or two segments left with one name, is an error naming the mapping
/// file and line. The rest pose is then named after its arms (nameRestPoseByArms). Without a
/// profile the motion is left as it is.
inline void applySkeletonProfile(Motion& motion, const MappingFile& file) {
  if (file.skeleton.empty()) return;
  std::vector<std::string> names = motion.segments;
  for (const MappingFile::SkeletonName& n : file.skeleton) {
    const int i = motion.findSegment(n.joint);
    if (i < 0)
      throw Error(file.source + ":" + std::to_string(n.line) + ": skeleton: joint '" + n.joint +
                  "' is not in " + motion.source +
                  " (nearest: " + nearestNames(n.joint, motion.segments) + ")");
    names[std::size_t(i)] = n.segment;
  }
  for (std::size_t i = 0; i < names.size(); ++i)
    for (std::size_t j = i + 1; j < names.size(); ++j)
      if (names[i] == names[j])
        throw Error(file.source + ": skeleton: " + motion.source + " would have two segments '" +
                    names[i] + "' (its joints '" + motion.segments[i] + "' and '" +
                    motion.segments[j] + "'); rename the other one too");
  motion.segments = names;
  motion.canonicalSkeleton = true;
  nameRestPoseByArms(motion);
  motion.format += ", named by the skeleton profile of " + file.source;
}

namespace detail {

/// The error for a link's human segment that the motion lacks: with the nearest names, or, for
/// a skeleton the reader did not recognise, what it is and how to name it.
inline std::string missingSegment(const std::string& at, const std::string& segment,
                                  const Motion& motion) {
  if (motion.canonicalSkeleton)
    return at + "human segment '" + segment + "' is not in " + motion.source +
           " (nearest: " + nearestNames(segment, motion.segments) +
           "; mark the link 'optional: true' if it may be absent)";
  std::string joints;
  for (std::size_t i = 0; i < motion.segments.size() && i < 60; ++i)
    joints += (i ? ", " : "") + motion.segments[i];
  if (motion.segments.size() > 60) joints += ", ...";
  const std::string root = motion.segments.empty() ? "Hips" : motion.segments[0];
  return at + "human segment '" + segment + "' is not in " + motion.source + ": its " +
         motion.format + " was not recognised (the reader knows the CMU MotionBuilder-, " +
         "3dsMax- and DAZ-friendly exports, LAFAN1 and Mixamo), so its joints keep their names: " +
         joints + ". Name them in the mapping with a skeleton profile, e.g. skeleton: {" + root +
         ": Pelvis, ...: T8, ...: LeftUpperArm}";
}

}  // namespace detail

/// The link map for one robot and one motion: segment names resolved against the motion, robot
/// links checked against the model, and the rotations the file leaves out found by calibration
/// (design.md §2.2): Hi_R_Ri = (I_R_Hi)ᵀ · I_R_Ri in the calibration pose, the human orientation
/// averaged over the calibration window, the robot with its base at the identity in the posture
/// solved from the person's calibration frame (its limb directions), the file's calibration
/// joint values the initial guess (`calibration_posture: listed`: those values as they are).
/// `posture`, when given, receives the solve's result. Errors name the mapping file and line, as
/// do the mapping checks (io/mapping_checks.hpp): two mapped links on one rigid body and legs
/// that hang from another link than Pelvis's are errors; a `robot_forward` the knees contradict
/// and calibration joints outside the limits are `warnings`, when given.
inline LinkMap resolveMapping(const MappingFile& file, const Model& robot, const Motion& motion,
                              CalibrationPosture* posture = nullptr,
                              std::vector<std::string>* warnings = nullptr) {
  const std::string& src = file.source;
  if (file.floatingBase != robot.floatingBase())
    throw Error(src + ": floating_base is " + (file.floatingBase ? "true" : "false") +
                " but the robot was loaded with a " +
                (robot.floatingBase() ? "floating" : "fixed") + " base");
  LinkMap map;
  map.segments = motion.segments;
  // The calibration pose: the first the motion has.
  bool needCalibration = false;
  for (const auto& l : file.links)
    needCalibration = needCalibration || (!l.rotation && motion.findSegment(l.human) >= 0);
  const MappingFile::CalibrationPose* pose = nullptr;
  std::vector<const HumanFrame*> window;
  if (needCalibration) {
    std::string tried;
    for (const auto& c : file.calibration) {
      if (c.frame.empty()) {
        if (c.index >= int(motion.frames.size())) {
          tried += " #" + std::to_string(c.index);
          continue;
        }
        pose = &c;
        const int count = c.window > 0 ? c.window : 5;
        for (int k = c.index; k < std::min<int>(c.index + count, int(motion.frames.size())); ++k)
          window.push_back(&motion.frames[k]);
        break;
      }
      if (const HumanFrame* f = motion.findCalibrationFrame(c.frame)) {
        pose = &c;
        window.push_back(f);
        break;
      }
      tried += " " + c.frame;
    }
    if (!pose) {
      std::string names;
      for (const auto& [label, frame] : motion.calibrationFrames) names += " " + label;
      throw Error(src + ": some links have no rotation and none of the calibration poses (" +
                  (tried.empty() ? std::string(" none given") : tried) + " ) is in " +
                  motion.source + " (it has:" + (names.empty() ? " no calibration frame" : names) +
                  ")");
    }
  }
  Eigen::VectorXd s = Eigen::VectorXd::Zero(robot.variableCount());
  if (pose)
    for (const auto& [joint, value] : pose->joints) {
      const int v = robot.findVariable(joint);
      if (v < 0) {
        std::vector<std::string> names;
        for (const Variable& var : robot.variables()) names.push_back(var.name);
        throw Error(src + ":" + std::to_string(pose->line) + ": calibration: robot '" +
                    robot.name() + "' has no joint '" + joint +
                    "' (nearest: " + nearestNames(joint, names) + ")");
      }
      s[v] = value;
    }
  Data data(robot);
  forwardKinematics(robot, data, Pose{}, s);
  // Heading: turn the person (whose pelvis x axis is forward, in MVN and in BVH after the Z-up
  // turn) to face where the robot's base faces in the calibration pose.
  Matrix3 Y = Matrix3::Identity();
  const int pelvis = motion.findSegment(file.baseLink >= 0 ? file.links[file.baseLink].human
                                                           : std::string("Pelvis"));
  if (pose && pelvis >= 0) {
    const Vector3 human = meanOrientation(window, pelvis).toRotationMatrix().col(0);
    const Vector3 robotFront = data.oMb[0].R * file.robotForward;
    const double turn =
        std::atan2(robotFront.y(), robotFront.x()) - std::atan2(human.y(), human.x());
    Y = axisAngle(Vector3::UnitZ(), turn);
  }
  map.robotWorld_R_humanWorld = Y;
  if (!robot.floatingBase() && file.removeTurning && pelvis >= 0) {
    // Hold the pelvis at the robot's forward heading (where calibration turned it).
    const Vector3 robotFront = data.oMb[0].R * file.robotForward;
    map.turnSegment = pelvis;
    map.turnReferenceYaw = std::atan2(robotFront.y(), robotFront.x());
  }
  // The links the file gives no rotation, calibrated together at the file's posture.
  LinkMap calibrated;
  calibrated.segments = map.segments;
  calibrated.robotWorld_R_humanWorld = Y;
  std::vector<std::size_t> calibratedLinks;
  std::vector<detail::MappingEntry> resolved;
  for (std::size_t i = 0; i < file.links.size(); ++i) {
    const MappingFile::Link& l = file.links[i];
    const std::string at = src + ":" + std::to_string(l.line) + ": ";
    const int segment = motion.findSegment(l.human);
    if (segment < 0 && l.optional) continue;
    if (segment < 0) throw Error(detail::missingSegment(at, l.human, motion));
    if (robot.findFrame(l.robot) < 0) {
      std::vector<std::string> names;
      for (const Frame& f : robot.frames()) names.push_back(f.name);
      throw Error(at + "robot '" + robot.name() + "' has no link '" + l.robot +
                  "' (nearest: " + nearestNames(l.robot, names) + ")");
    }
    resolved.push_back({&l, robot.findFrame(l.robot)});
    if (!l.rotation) {
      calibratedLinks.push_back(map.links.size());
      calibrated.links.push_back({l.robot, segment});
    }
    map.links.push_back(
        {l.robot, segment, l.rotation.value_or(Matrix3::Identity()), l.weight, l.gain});
  }
  detail::checkOneLinkPerBody(file, robot, resolved);
  detail::checkLegsHangFromPelvis(file, robot, resolved);
  if (!calibratedLinks.empty()) {
    // The robot's posture solved from the person's frame, the listed joints the initial guess.
    CalibrationPosture solved;
    solved.listed = solved.joints = s;
    if (file.solveCalibrationPosture) {
      const std::vector<int>& parents = !motion.segmentParents.empty() ? motion.segmentParents
                                        : motion.segments == mvnSegmentNames()
                                            ? mvnSegmentParents()
                                            : motion.segmentParents;
      solved = solveCalibrationPosture(robot, map, parents, window, s);
      s = solved.joints;
    }
    if (posture) *posture = solved;
    calibrateLinkMap(calibrated, robot, Pose{}, s, window);
    for (std::size_t j = 0; j < calibratedLinks.size(); ++j)
      map.links[calibratedLinks[j]].H_R_R = calibrated.links[j].H_R_R;
  }
  if (warnings) {
    detail::checkForward(file, robot, *warnings);
    detail::checkCalibrationJoints(file, robot, *warnings);
  }
  map.headingLink = file.baseLink;
  return map;
}

}  // namespace retarget
