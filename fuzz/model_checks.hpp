#pragma once
// What the model fuzz targets (URDF, MJCF) run on every model a loader accepts: forward
// kinematics, every frame's Jacobian and the centre of mass at the zero posture. A crash,
// sanitizer report or exception there is a finding.
#include <Eigen/Core>

#include "retarget/kinematics/center_of_mass.hpp"
#include "retarget/kinematics/forward_kinematics.hpp"
#include "retarget/kinematics/jacobian.hpp"

namespace retarget::fuzz {

inline void exercise(const Model& model) {
  Data data(model);
  const Eigen::VectorXd s = Eigen::VectorXd::Zero(model.variableCount());
  forwardKinematics(model, data, Pose{}, s);
  Eigen::MatrixXd J(6, model.nv());
  for (int f = 0; f < model.frameCount(); ++f) frameJacobian(model, data, f, J);
  centerOfMass(model, data);
}

}  // namespace retarget::fuzz
