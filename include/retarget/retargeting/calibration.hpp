#pragma once
// Calibration of the link map from one shared pose (DESIGN §2.2): with the person and the robot
// in the same posture (e.g. both standing with the arms along the body), each mapped link's
// constant rotation is Hi_R_Ri = (I_R_Hi)ᵀ · I_R_Ri. Both must be expressed in the same world
// with the same heading (the person facing where the robot's base faces); averaging over a
// window of frames and heading alignment are the mapping-file layer's job.

#include <Eigen/Core>
#include <string>

#include "retarget/core/error.hpp"
#include "retarget/kinematics/forward_kinematics.hpp"
#include "retarget/retargeting/human_frame.hpp"
#include "retarget/retargeting/link_map.hpp"

namespace retarget {

/// Sets H_R_R of every link of `map` from the human frame `pose` and the robot posture
/// (robotBase, robotJoints). Throws naming the segment when the frame lacks it or holds a
/// non-unit quaternion, or naming the link when the robot has none of that name.
inline void calibrateLinkMap(LinkMap& map, const Model& robot, const Pose& robotBase,
                             const Eigen::VectorXd& robotJoints, const HumanFrame& pose) {
  if (robotJoints.size() != robot.variableCount())
    throw Error("calibrateLinkMap: robot '" + robot.name() + "' has " +
                std::to_string(robot.variableCount()) + " joint coordinates, got " +
                std::to_string(robotJoints.size()));
  Data data(robot);
  forwardKinematics(robot, data, robotBase, robotJoints);
  for (MappedLink& link : map.links) {
    std::string segment = "number " + std::to_string(link.segment);  // ("#" + s trips GCC 12)
    if (link.segment >= 0 && link.segment < static_cast<int>(map.segments.size()))
      segment = "'" + map.segments[link.segment] + "'";
    if (link.segment < 0 || link.segment >= pose.segmentCount())
      throw Error("calibrateLinkMap: the calibration frame has no segment " + segment);
    const Quaternion& q = pose.orientations[link.segment];
    if (!q.coeffs().allFinite() || std::abs(q.norm() - 1.0) > 1e-3)
      throw Error("calibrateLinkMap: segment " + segment +
                  " has a non-finite or non-unit orientation in the calibration frame");
    const Matrix3 I_R_H = q.normalized().toRotationMatrix();
    const Matrix3 I_R_R = updateFramePlacement(robot, data, robot.frameIndex(link.robotLink)).R;
    link.H_R_R = orthonormalize(I_R_H.transpose() * I_R_R);
  }
}

}  // namespace retarget
