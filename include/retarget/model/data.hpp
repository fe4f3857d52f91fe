#pragma once
// The workspace the kinematics algorithms write (design.md §3, Model/Data split): sized once from
// a Model, then reused every tick without allocation.

#include <vector>

#include "retarget/model/model.hpp"

namespace retarget {

struct Data {
  explicit Data(const Model& model)
      : oMb((model.bodyCount())),
        axis((model.bodyCount()), Vector3::Zero()),
        oMf((model.frameCount())),
        subtreeMoment((model.bodyCount()), Vector3::Zero()),
        jointAngle(static_cast<std::size_t>(model.bodyCount()), 0.0),
        jointSin(jointAngle),
        jointCos(jointAngle) {}

  std::vector<Pose> oMb;               // world pose of each body (forwardKinematics)
  std::vector<Vector3> axis;           // world direction of each body's joint axis
  std::vector<Pose> oMf;               // world pose of each frame (updateFramePlacements)
  std::vector<Vector3> subtreeMoment;  // Σ m·c (world) over each body's subtree (centerOfMass)
  Vector3 com = Vector3::Zero();       // world centre of mass (centerOfMass)
  // Each body's joint position, and its sine and cosine (forwardKinematics' scratch, computed in
  // one vectorised pass).
  std::vector<double> jointAngle, jointSin, jointCos;
};

}  // namespace retarget
