#pragma once
// One sample of the human: per segment, world orientation I_R_H, world angular velocity I_ω_H
// and world position. Segment i is whatever the link map calls segment i (the motion readers
// use the 23 Xsens segment names; design.md §1). This is the one in-memory type every motion
// source produces and the retargeter consumes.

#include <Eigen/Core>
#include <string>
#include <vector>

#include "retarget/lie/so3.hpp"

namespace retarget {

/// The 23 segments of Xsens MVN, the canonical segment names of this library.
inline const std::vector<std::string>& mvnSegmentNames() {
  static const std::vector<std::string> names = {"Pelvis",
                                                 "L5",
                                                 "L3",
                                                 "T12",
                                                 "T8",
                                                 "Neck",
                                                 "Head",
                                                 "RightShoulder",
                                                 "RightUpperArm",
                                                 "RightForeArm",
                                                 "RightHand",
                                                 "LeftShoulder",
                                                 "LeftUpperArm",
                                                 "LeftForeArm",
                                                 "LeftHand",
                                                 "RightUpperLeg",
                                                 "RightLowerLeg",
                                                 "RightFoot",
                                                 "RightToe",
                                                 "LeftUpperLeg",
                                                 "LeftLowerLeg",
                                                 "LeftFoot",
                                                 "LeftToe"};
  return names;
}

/// The parent of each of mvnSegmentNames() in the MVN body tree (−1 for the pelvis): the spine
/// and head from the pelvis, the shoulders from T8, the legs from the pelvis.
inline const std::vector<int>& mvnSegmentParents() {
  static const std::vector<int> parents = {-1, 0,  1,  2, 3,  4,  5,  4, 7,  8,  9, 4,
                                           11, 12, 13, 0, 15, 16, 17, 0, 19, 20, 21};
  return parents;
}

struct HumanFrame {
  double time = 0.0;                       // seconds
  std::vector<Quaternion> orientations;    // I_R_H per segment (unit quaternions)
  std::vector<Vector3> angularVelocities;  // I_ω_H per segment, rad/s (empty: not measured)
  std::vector<Vector3> positions;          // segment origin in the world, metres (may be empty)

  HumanFrame() = default;
  explicit HumanFrame(int segments)
      : orientations(static_cast<std::size_t>(segments), Quaternion::Identity()),
        angularVelocities(static_cast<std::size_t>(segments), Vector3::Zero()),
        positions(static_cast<std::size_t>(segments), Vector3::Zero()) {}

  int segmentCount() const { return static_cast<int>(orientations.size()); }
};

}  // namespace retarget
