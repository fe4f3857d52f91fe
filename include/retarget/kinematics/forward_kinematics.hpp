#pragma once
// Forward kinematics over the merged tree: one pass root to leaves, one rotation per moving
// joint. Frames (URDF links) are placed on demand from their body.

#include <Eigen/Core>
#include <cmath>

#include "retarget/lie/sin_cos.hpp"
#include "retarget/model/data.hpp"

namespace retarget {

/// Position of the joint that moves `body`, from the independent coordinates s (mimic joints
/// included).
inline double jointPosition(const Body& body, const Eigen::Ref<const Eigen::VectorXd>& s) {
  return body.multiplier * s[body.variable] + body.offset;
}

/// What forwardKinematics computes: the bodies' world poses, or their world rotations only
/// (and the joint axes, in both), which is all that orientation targets and joint-space
/// constraints read; the positions then keep their last values (a pass with fewer products).
enum class KinematicsScope { Poses, Rotations };

/// World poses of all bodies and world joint axes. `world_M_base` is the base pose (for a fixed
/// base, where the robot is mounted; usually identity). `s` has model.variableCount() entries.
template <KinematicsScope scope = KinematicsScope::Poses>
inline void forwardKinematics(const Model& model, Data& data, const Pose& world_M_base,
                              const Eigen::Ref<const Eigen::VectorXd>& s) {
  constexpr bool positions = scope == KinematicsScope::Poses;
  data.oMb[0] = world_M_base;
  // Every joint's sine and cosine first, in one vectorised pass (libm, one call per joint, cannot
  // be vectorised).
  const int bodies = model.bodyCount();
  double* angle = data.jointAngle.data();
  for (int b = 1; b < bodies; ++b) angle[b] = jointPosition(model.body(b), s);
  sinCos(angle + 1, bodies - 1, data.jointSin.data() + 1, data.jointCos.data() + 1);
  for (const int b : model.bodiesByDepth()) {
    const Body& body = model.body(b);
    const Pose& parent = data.oMb[body.parent];
    Pose& oMb = data.oMb[b];
    // Joint frame at zero position.
    if constexpr (positions) oMb.p = parent.p + parent.R * body.parent_M_joint.p;
    const double q = angle[b], sinQ = data.jointSin[b], cosQ = data.jointCos[b];
    if (body.axisIndex >= 0 && body.type != JointType::Prismatic) {
      // The common case, axis σ e_k: (R_parent · R_joint) · R_k(σq) keeps column k (the world
      // axis) and mixes the other two, written from the unrotated frame's columns directly
      // (R_parent itself for a translation-only origin, no copy).
      Matrix3 rotatedOrigin;
      if (!body.originTranslationOnly) rotatedOrigin.noalias() = parent.R * body.parent_M_joint.R;
      const Matrix3& R = body.originTranslationOnly ? parent.R : rotatedOrigin;
      const int k = body.axisIndex, i = (k + 1) % 3, j = (k + 2) % 3;
      const double c = cosQ, sn = body.axisSign * sinQ;  // of the angle σ q
      oMb.R.col(k) = R.col(k);
      oMb.R.col(i) = c * R.col(i) + sn * R.col(j);
      oMb.R.col(j) = c * R.col(j) - sn * R.col(i);
      data.axis[b] = body.axisSign * R.col(k);  // = R · (σ e_k), exactly
      continue;
    }
    // Products into named matrices (noalias): Eigen's aliasing-safe temporaries were written and
    // read back in pieces of different widths, which stalls the loads that forward the stores.
    Matrix3 R0;
    if (body.originTranslationOnly)
      R0 = parent.R;
    else
      R0.noalias() = parent.R * body.parent_M_joint.R;
    const Vector3& a = body.axis;
    Vector3& w = data.axis[b];
    w.noalias() = R0 * a;
    if (body.type == JointType::Prismatic) {
      oMb.R = R0;
      if constexpr (positions) oMb.p += w * q;
      continue;
    }
    // R0 · Rot(a, q) by columns (Rodrigues): R0 e_m turned about the world axis w = R0 a is
    // c R0 e_m + s R0 (a × e_m) + (1 − c) a_m w.
    const double c = cosQ, sn = sinQ, t = 1.0 - c;
    const Vector3 r0 = R0.col(0), r1 = R0.col(1), r2 = R0.col(2);
    oMb.R.col(0) = c * r0 + sn * (a.z() * r1 - a.y() * r2) + (t * a.x()) * w;
    oMb.R.col(1) = c * r1 + sn * (a.x() * r2 - a.z() * r0) + (t * a.y()) * w;
    oMb.R.col(2) = c * r2 + sn * (a.y() * r0 - a.x() * r1) + (t * a.z()) * w;
  }
}

/// World pose of one frame, from the body poses of the last forwardKinematics; also stored in
/// data.oMf.
inline const Pose& updateFramePlacement(const Model& model, Data& data, int frame) {
  const Frame& f = model.frame(frame);
  Pose& oMf = data.oMf[frame];
  oMf = data.oMb[f.body] * f.body_M_frame;
  return oMf;
}

/// World poses of all frames.
inline void updateFramePlacements(const Model& model, Data& data) {
  for (int f = 0; f < model.frameCount(); ++f) updateFramePlacement(model, data, f);
}

}  // namespace retarget
