#pragma once
// World-aligned Jacobians. Row layout (linear; angular): J ν = (ṗ, ω) of a point fixed to a
// body, ν as in model.hpp. A body's Jacobian has non-zero columns only for the base and for the
// joints on its path to the root, so the primitive here visits exactly those columns; the dense
// writers below are built on it, and so can tree-sparse normal matrices be.

#include <Eigen/Core>
#include <vector>

#include "retarget/model/data.hpp"

namespace retarget {

/// Calls visit(column, linear, angular) for each column of ν that moves the point `point`
/// (world coordinates) fixed to `body`: the 6 base columns first when the base floats, then each
/// supporting joint from the body towards the root. A variable can appear more than once when
/// mimic joints share it on one path: callers accumulate.
template <class Visitor>
void visitSupport(const Model& model, const Data& data, int body, const Vector3& point,
                  Visitor&& visit) {
  if (model.floatingBase()) {
    // v = v_B + ω_B × (point − p_B)
    const Vector3 r = point - data.oMb[0].p;
    for (int k = 0; k < 3; ++k) visit(k, Vector3::Unit(k).eval(), Vector3::Zero().eval());
    for (int k = 0; k < 3; ++k) {
      const Vector3 e = Vector3::Unit(k);
      visit(3 + k, e.cross(r).eval(), e);
    }
  }
  for (int b = body; b > 0; b = model.body(b).parent) {
    const Body& joint = model.body(b);
    const Vector3 a = joint.multiplier * data.axis[b];
    if (joint.type == JointType::Prismatic)
      visit(model.column(joint.variable), a, Vector3::Zero().eval());
    else
      visit(model.column(joint.variable), a.cross(point - data.oMb[b].p).eval(), a);
  }
}

/// Angular-only variant of visitSupport: visit(column, angular).
template <class Visitor>
void visitAngularSupport(const Model& model, const Data& data, int body, Visitor&& visit) {
  if (model.floatingBase())
    for (int k = 0; k < 3; ++k) visit(3 + k, Vector3::Unit(k).eval());
  for (int b = body; b > 0; b = model.body(b).parent) {
    const Body& joint = model.body(b);
    if (joint.type == JointType::Prismatic) continue;
    visit(model.column(joint.variable), (joint.multiplier * data.axis[b]).eval());
  }
}

/// The non-zero columns of a Jacobian: J = Σₖ values.col(k) · e_{columns[k]}ᵀ. Sized once for a
/// model (the deepest path cannot exceed every body plus the base), filled without allocation.
/// A column index can repeat (mimic joints on one path); a sum over entries is still exact.
struct SparseJacobian {
  explicit SparseJacobian(const Model& model)
      : columns(model.baseDofs() + model.bodyCount()),
        values(6, model.baseDofs() + model.bodyCount()) {}

  std::vector<int> columns;
  Eigen::Matrix<double, 6, Eigen::Dynamic> values;  // (linear; angular) per entry
  int size = 0;

  /// Expands into a dense 6 × nv matrix (for checks and for callers that want it dense).
  void toDense(Eigen::Ref<Eigen::MatrixXd> J) const {
    J.setZero();
    for (int k = 0; k < size; ++k) J.col(columns[k]) += values.col(k);
  }
};

/// Sparse form of frameJacobian: only the columns that move the frame.
inline void frameJacobian(const Model& model, const Data& data, int frame, SparseJacobian& J) {
  const Frame& f = model.frame(frame);
  const Vector3 origin = data.oMb[f.body].act(f.body_M_frame.p);
  J.size = 0;
  visitSupport(model, data, f.body, origin, [&](int c, const Vector3& lin, const Vector3& ang) {
    J.columns[J.size] = c;
    J.values.col(J.size).head<3>() = lin;
    J.values.col(J.size).tail<3>() = ang;
    ++J.size;
  });
}

/// 6 × nv Jacobian (linear; angular) of the origin of `frame`. Needs forwardKinematics.
inline void frameJacobian(const Model& model, const Data& data, int frame,
                          Eigen::Ref<Eigen::MatrixXd> J) {
  const Frame& f = model.frame(frame);
  const Vector3 origin = data.oMb[f.body].act(f.body_M_frame.p);
  J.setZero();
  visitSupport(model, data, f.body, origin, [&](int c, const Vector3& lin, const Vector3& ang) {
    J.col(c).head<3>() += lin;
    J.col(c).tail<3>() += ang;
  });
}

/// 3 × nv angular Jacobian of `frame` (the same for every point of its body).
inline void frameAngularJacobian(const Model& model, const Data& data, int frame,
                                 Eigen::Ref<Eigen::MatrixXd> J) {
  J.setZero();
  visitAngularSupport(model, data, model.frame(frame).body,
                      [&](int c, const Vector3& ang) { J.col(c) += ang; });
}

/// 3 × nv linear Jacobian of a point fixed to `body`, given in world coordinates.
inline void pointJacobian(const Model& model, const Data& data, int body, const Vector3& point,
                          Eigen::Ref<Eigen::MatrixXd> J) {
  J.setZero();
  visitSupport(model, data, body, point,
               [&](int c, const Vector3& lin, const Vector3&) { J.col(c) += lin; });
}

}  // namespace retarget
