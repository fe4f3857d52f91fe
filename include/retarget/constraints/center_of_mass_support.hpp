#pragma once
// CenterOfMassSupport: the ground projection of the robot's centre of mass after the step stays
// inside the support polygon (DESIGN §2.4), the convex hull of the stance feet's sole corners
// shrunk by a margin. Each edge of the hull, outward normal n and offset d (n·p ≤ d inside),
// gives one row of the linearised condition n·(c + J_com ν dt) ≤ d − margin:
//
//   n·J_com,xy ν ≤ (d − margin − n·c_xy) / dt.
//
// The ground is the world's x–y plane. Feet are named sole frames with a rectangle
// (length along the sole's x, width along its y) centred on the frame; setStance() says which
// feet bear weight (per tick, noexcept). With no foot in stance there is no support to keep the
// CoM over and the rows are inactive (a robot in flight); a polygon too small for the margin
// makes the rows infeasible, which the retargeter then relaxes (lowest priority last).
//
// The rows are fixed in number (kMaxEdges, unused ones 0·ν ≤ 0), so the QP is sized once.

#include <Eigen/Core>
#include <array>
#include <cmath>
#include <string>
#include <vector>

#include "retarget/constraints/constraint.hpp"
#include "retarget/constraints/support_polygon.hpp"
#include "retarget/core/error.hpp"
#include "retarget/kinematics/center_of_mass.hpp"

namespace retarget {

class CenterOfMassSupport {
 public:
  static constexpr bool needsRows = true;
  static constexpr int kMaxFeet = 4;
  static constexpr int kMaxEdges = 4 * kMaxFeet;  // a hull of 4 rectangles has at most 16 edges

  explicit CenterOfMassSupport(const Model& model) : frames_(model) {
    jacobian_.setZero(3, model.nv());
  }

  /// Adds a foot: its sole frame (a URDF link; `offset`: the sole's centre in that frame) and
  /// its rectangle, length × width in metres. Feet are added at set-up, before the retargeter
  /// is built from this constraint.
  /// Returns its index for setStance(). Throws on an unknown frame or a bad size.
  int addFoot(const std::string& soleFrame, double length, double width,
              const Vector3& offset = Vector3::Zero()) {
    if (static_cast<int>(feet_.size()) == kMaxFeet)
      throw Error("CenterOfMassSupport: at most " + std::to_string(kMaxFeet) + " feet");
    const int frame = frames_.index(soleFrame, "CenterOfMassSupport");
    feet_.push_back(
        {Sole::make(frame, soleFrame, length, width, offset, "CenterOfMassSupport"), true});
    return static_cast<int>(feet_.size()) - 1;
  }

  /// Which feet bear weight from the next step on (false for an unknown index).
  bool setStance(int foot, bool stance) noexcept {
    if (foot < 0 || foot >= static_cast<int>(feet_.size())) return false;
    feet_[static_cast<std::size_t>(foot)].stance = stance;
    return true;
  }
  bool stance(int foot) const { return feet_[static_cast<std::size_t>(foot)].stance; }

  /// Distance (m) the CoM projection keeps from the polygon's edges (≥ 0).
  void setMargin(double margin) {
    if (!(margin >= 0.0) || !std::isfinite(margin))
      throw Error("CenterOfMassSupport: margin must be finite and ≥ 0");
    margin_ = margin;
  }
  double margin() const { return margin_; }

  int rows() const { return feet_.empty() ? 0 : kMaxEdges; }  // fixed once the feet are added

  /// The hull of the last apply(): vertices counter-clockwise (x, y), count.
  int hullSize() const { return hullSize_; }
  const Eigen::Vector2d& hullVertex(int i) const { return hull_[static_cast<std::size_t>(i)]; }

  void apply(const ConstraintContext& c, QpProblem& p, int firstRow) noexcept {
    hullSize_ = 0;
    if (feet_.empty()) return;
    p.A.middleRows(firstRow, kMaxEdges).setZero();
    p.b.segment(firstRow, kMaxEdges).setZero();
    // Corners of the stance soles, in the ground plane.
    std::array<Eigen::Vector2d, 4 * kMaxFeet> corners;
    int n = 0;
    for (const Foot& foot : feet_) {
      if (!foot.stance) continue;
      const Pose sole = foot.sole.pose(c.model, c.data);
      for (int k = 0; k < 4; ++k)
        corners[static_cast<std::size_t>(n++)] = foot.sole.corner(sole, k).head<2>();
    }
    hullSize_ = convexHull(corners.data(), n, hull_.data());
    if (hullSize_ < 3) return;  // no support (in flight): nothing to keep the CoM over
    const Vector3 com = centerOfMass(c.model, c.data);
    centerOfMassJacobian(c.model, c.data, jacobian_);
    const double inverseDt = 1.0 / c.dt;
    for (int e = 0; e < hullSize_; ++e) {
      Eigen::Vector2d normal;
      double d;
      if (!hullEdge(hull_.data(), hullSize_, e, normal, d)) continue;
      p.A.row(firstRow + e) = normal.x() * jacobian_.row(0) + normal.y() * jacobian_.row(1);
      p.b[firstRow + e] = (d - margin_ - normal.dot(com.head<2>())) * inverseDt;
    }
  }

 private:
  struct Foot {
    Sole sole;
    bool stance;
  };

  FrameNames frames_;
  std::vector<Foot> feet_;
  double margin_ = 0.01;
  Eigen::MatrixXd jacobian_;
  std::array<Eigen::Vector2d, 4 * kMaxFeet + 1> hull_{};  // convexHull needs n + 1
  int hullSize_ = 0;
};
static_assert(RetargetingConstraint<CenterOfMassSupport>);

}  // namespace retarget
