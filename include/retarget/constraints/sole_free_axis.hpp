#pragma once
// Which axis of a sole the robot's ankle cannot turn it about, found from the kinematic tree:
// the ankle is the group of revolute joints nearest the sole whose axes pass through one point
// (within a third of the sole's length of the lowest joint; the knee's is a shank away), and
// a sole axis outside the span of the group's axes (by more than 30°) is free. A leg with an
// ankle pitch and no roll then has a free roll: its sole can be held flat only by turning the
// whole leg, and FootContact lets it rest on an edge instead (support_polygon.hpp).

#include <Eigen/Core>
#include <Eigen/SVD>
#include <string>

#include "retarget/constraints/support_polygon.hpp"
#include "retarget/kinematics/forward_kinematics.hpp"

namespace retarget {

/// The free axis of the sole on frame `soleFrame` (length along its x, m), at the zero
/// posture. None when the ankle turns the sole about both its x and y axes, or about neither
/// (a sole no joint turns about either holds nothing flat by edges: it is left to the whole
/// leg). Throws on an unknown frame.
inline SoleFreeAxis soleFreeAxis(const Model& model, const std::string& soleFrame,
                                 double soleLength) {
  const Frame& frame = model.frame(model.frameIndex(soleFrame));
  Data data(model);
  forwardKinematics(model, data, Pose::identity(), Eigen::VectorXd::Zero(model.variableCount()));
  const Matrix3 sole = (data.oMb[frame.body] * frame.body_M_frame).R;
  Eigen::Matrix3d axes = Eigen::Matrix3d::Zero();  // the ankle's joint axes (world), columns
  int count = 0;
  Vector3 ankle = Vector3::Zero();
  for (int b = frame.body; b > 0 && count < 3; b = model.body(b).parent) {
    const Body& body = model.body(b);
    if (body.type != JointType::Revolute && body.type != JointType::Continuous) continue;
    const Vector3 axis = data.oMb[b].R * body.axis, at = data.oMb[b].p;
    if (count == 0)
      ankle = at;
    else if ((ankle - at).cross(axis).norm() > soleLength / 3.0)
      break;  // above the ankle: the knee
    axes.col(count++) = axis;
  }
  if (count == 0) return SoleFreeAxis::None;
  // The part of a sole axis outside the span of the ankle's axes.
  const Eigen::MatrixXd used = axes.leftCols(count);
  const Eigen::JacobiSVD<Eigen::MatrixXd> svd(used, Eigen::ComputeFullU);
  int rank = 0;
  for (int i = 0; i < count; ++i) rank += svd.singularValues()[i] > 0.5;
  const auto outside = [&](const Vector3& a) {
    const Eigen::MatrixXd span = svd.matrixU().leftCols(rank);
    return (a - span * (span.transpose() * a)).norm() > 0.5;  // sin 30°
  };
  const bool roll = outside(sole.col(0)), pitch = outside(sole.col(1));
  if (roll == pitch) return SoleFreeAxis::None;
  return roll ? SoleFreeAxis::Roll : SoleFreeAxis::Pitch;
}

}  // namespace retarget
