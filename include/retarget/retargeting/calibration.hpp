#pragma once
// Calibration of the link map from a shared pose (docs/design.md, "Calibration"): with the
// person and the robot in the same posture (e.g. both standing with the arms along the body),
// each mapped link's constant rotation is
//   Hi_R_Ri = (W · I_R_Hi)ᵀ · I_R_Ri,
// I_R_Hi the segment's orientation averaged over a window of frames, W the map's
// robotWorld_R_humanWorld (the heading turn that makes the person face where the robot faces,
// which the retargeter applies to every target), I_R_Ri the robot link's at the given posture.
// The mapping-file layer (io/mapping.hpp) chooses the frames, the posture and W, then calls this.

#include <Eigen/Core>
#include <string>
#include <vector>

#include "retarget/core/error.hpp"
#include "retarget/kinematics/forward_kinematics.hpp"
#include "retarget/lie/so3.hpp"
#include "retarget/retargeting/human_frame.hpp"
#include "retarget/retargeting/link_map.hpp"

namespace retarget {

/// Mean orientation of one segment over frames: the sign-aligned quaternion mean (q and −q are
/// one rotation), enough for the nearby samples of a calibration window.
inline Quaternion meanOrientation(const std::vector<const HumanFrame*>& window, int segment) {
  const Eigen::Vector4d reference = window.front()->orientations[segment].coeffs();
  Eigen::Vector4d sum = Eigen::Vector4d::Zero();
  for (const HumanFrame* f : window) {
    const Eigen::Vector4d q = f->orientations[segment].coeffs();
    sum += q.dot(reference) < 0 ? Eigen::Vector4d(-q) : q;
  }
  return Quaternion(Eigen::Vector4d(sum.normalized()));
}

/// Sets H_R_R of every link of `map` from the human frames `window` (averaged) and the robot
/// posture (robotBase, robotJoints), through map.robotWorld_R_humanWorld. Throws naming the
/// segment when a frame lacks it or holds a non-finite or non-unit quaternion, or naming the
/// link when the robot has none of that name.
inline void calibrateLinkMap(LinkMap& map, const Model& robot, const Pose& robotBase,
                             const Eigen::VectorXd& robotJoints,
                             const std::vector<const HumanFrame*>& window) {
  if (robotJoints.size() != robot.variableCount())
    throw Error("calibrateLinkMap: robot '" + robot.name() + "' has " +
                std::to_string(robot.variableCount()) + " joint coordinates, got " +
                std::to_string(robotJoints.size()));
  if (window.empty()) throw Error("calibrateLinkMap: no calibration frame");
  if (!isRotation(map.robotWorld_R_humanWorld))
    throw Error("calibrateLinkMap: the map's robotWorld_R_humanWorld is not a rotation matrix");
  Data data(robot);
  forwardKinematics(robot, data, robotBase, robotJoints);
  for (MappedLink& link : map.links) {
    std::string segment = "number " + std::to_string(link.segment);  // ("#" + s trips GCC 12)
    if (link.segment >= 0 && link.segment < static_cast<int>(map.segments.size()))
      segment = "'" + map.segments[link.segment] + "'";
    for (const HumanFrame* f : window) {
      if (link.segment < 0 || link.segment >= f->segmentCount())
        throw Error("calibrateLinkMap: the calibration frame has no segment " + segment);
      if (!isUnitQuaternion(f->orientations[link.segment]))
        throw Error("calibrateLinkMap: segment " + segment +
                    " has a non-finite or non-unit orientation in the calibration frame");
    }
    const int frame = robot.findFrame(link.robotLink);
    if (frame < 0)
      throw Error("calibrateLinkMap: robot '" + robot.name() + "' has no link '" + link.robotLink +
                  "'");
    const Matrix3 I_R_H =
        map.robotWorld_R_humanWorld * meanOrientation(window, link.segment).toRotationMatrix();
    const Matrix3 I_R_R = updateFramePlacement(robot, data, frame).R;
    link.H_R_R = orthonormalize(I_R_H.transpose() * I_R_R);
  }
}

/// One calibration frame.
inline void calibrateLinkMap(LinkMap& map, const Model& robot, const Pose& robotBase,
                             const Eigen::VectorXd& robotJoints, const HumanFrame& pose) {
  calibrateLinkMap(map, robot, robotBase, robotJoints, std::vector<const HumanFrame*>{&pose});
}

}  // namespace retarget
