#pragma once
// Centre of mass and its Jacobian. One backward pass accumulates each subtree's mass moment
// Σ m·c; a joint then moves the CoM as if the whole subtree's mass sat at the subtree's CoM:
// ∂c/∂sⱼ = aⱼ × (c_subtree − pⱼ) · m_subtree / M for a revolute joint, aⱼ · m_subtree / M for a
// prismatic one.

#include <Eigen/Core>

#include "retarget/model/data.hpp"

namespace retarget {

/// World centre of mass (needs forwardKinematics); also fills data.com and data.subtreeMoment.
inline const Vector3& centerOfMass(const Model& model, Data& data) {
  const int n = model.bodyCount();
  for (int b = 0; b < n; ++b) {
    const Inertial& in = model.body(b).inertial;
    data.subtreeMoment[b] = in.mass * data.oMb[b].act(in.com);
  }
  for (int b = n - 1; b > 0; --b) data.subtreeMoment[model.body(b).parent] += data.subtreeMoment[b];
  const double mass = model.totalMass();
  data.com = mass > 0.0 ? (data.subtreeMoment[0] / mass).eval() : data.oMb[0].p;
  return data.com;
}

/// 3 × nv Jacobian of the centre of mass (needs centerOfMass). A massless robot has J = 0.
inline void centerOfMassJacobian(const Model& model, const Data& data,
                                 Eigen::Ref<Eigen::MatrixXd> J) {
  J.setZero();
  const double mass = model.totalMass();
  if (mass <= 0.0) return;
  if (model.floatingBase()) {
    J.leftCols<3>().setIdentity();
    J.middleCols<3>(3) = -hat(data.com - data.oMb[0].p);  // ω_B × (c − p_B)
  }
  for (int b = 1; b < model.bodyCount(); ++b) {
    const Body& body = model.body(b);
    if (body.subtreeMass <= 0.0) continue;
    const Vector3 a = body.multiplier * data.axis[b];
    const double share = body.subtreeMass / mass;
    if (body.type == JointType::Prismatic) {
      J.col(model.column(body.variable)) += share * a;
    } else {
      const Vector3 subtreeCom = data.subtreeMoment[b] / body.subtreeMass;
      J.col(model.column(body.variable)) += share * a.cross(subtreeCom - data.oMb[b].p);
    }
  }
}

}  // namespace retarget
