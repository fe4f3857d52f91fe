#pragma once
// CenterOfMassSupport: the ground projection of the robot's centre of mass after the step stays
// inside the support polygon (design.md §2.4), the convex hull of the stance feet's sole corners
// shrunk by a margin. Each edge of the hull, outward normal n and offset d (n·p ≤ d inside),
// gives one row of the linearised condition n·(c + J_com ν dt) ≤ d − margin:
//
//   n·J_com,xy ν ≤ (d − margin − n·c_xy) / dt.
//
// The ground is the world's x–y plane. Feet are named sole frames with a rectangle
// (length along the sole's x, width along its y) centred on the frame; setStance() says which
// feet bear weight (per tick, noexcept). A sole with a free axis (setFreeAxis: one that may
// rest on an edge) counts the corners it rests on, those within Sole::kResting of its lowest;
// while the stance soles rest on an edge only (a free-axis sole still being turned flat), the
// CoM is kept over all the feet on the ground instead. With no foot in stance there is no
// support to keep the CoM over and the rows are inactive (a robot in flight); a polygon too
// small for the margin makes the rows infeasible, which the retargeter then relaxes (lowest
// priority last).
//
// A CoM already outside the polygon (the support just shrank: a foot lifted, or the host named
// a smaller support to move the weight to) is brought back in at the return speed v
// (setReturnSpeed): the row's right side is max((d − margin − n·c)/dt, −v), so the CoM is asked
// to approach the polygon by v·dt per step instead of reaching it in one step, which the joint
// velocity limits rarely allow. The default v = ∞ is the one-step form.
//
// While the CoM moves over to a smaller support, the feet still on the ground bound it too
// (setContact: a foot on the ground that is not counted for the support, such as one about to
// lift): the hull of stance and contact feet gives a second set of rows, so that the CoM moves
// within the feet it stands on and not around them.
//
// The rows are fixed in number (kMaxEdges, unused ones 0·ν ≤ 0), so the QP is sized once.

#include <Eigen/Core>
#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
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
  static constexpr int kRows = 2 * kMaxEdges;     // the support's edges, then the contact hull's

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

  /// The axis sole `foot` may turn about (then it supports by the corners it rests on);
  /// set-up; false for an unknown index.
  bool setFreeAxis(int foot, SoleFreeAxis axis) noexcept {
    if (foot < 0 || foot >= footCount()) return false;
    feet_[static_cast<std::size_t>(foot)].sole.free = axis;
    return true;
  }

  /// Which feet bear weight from the next step on (false for an unknown index).
  bool setStance(int foot, bool stance) noexcept {
    if (foot < 0 || foot >= static_cast<int>(feet_.size())) return false;
    feet_[static_cast<std::size_t>(foot)].stance = stance;
    return true;
  }
  /// Whether foot `foot` bears weight; false for an unknown index.
  bool stance(int foot) const {
    return foot >= 0 && foot < footCount() && feet_[static_cast<std::size_t>(foot)].stance;
  }
  int footCount() const { return static_cast<int>(feet_.size()); }

  /// Whether a foot is on the ground without being counted for the support (the CoM stays
  /// within the hull of stance and contact feet); false by default.
  bool setContact(int foot, bool contact) noexcept {
    if (foot < 0 || foot >= static_cast<int>(feet_.size())) return false;
    feet_[static_cast<std::size_t>(foot)].contact = contact;
    return true;
  }

  /// Distance (m) the CoM projection keeps from the polygon's edges (≥ 0).
  void setMargin(double margin) {
    if (!(margin >= 0.0) || !std::isfinite(margin))
      throw Error("CenterOfMassSupport: margin must be finite and ≥ 0");
    margin_ = margin;
  }
  double margin() const { return margin_; }

  /// Speed (m/s, > 0; ∞ by default) at which a CoM outside the polygon is brought back in.
  void setReturnSpeed(double speed) {
    if (!(speed > 0.0)) throw Error("CenterOfMassSupport: return speed must be > 0");
    returnSpeed_ = speed;
  }
  double returnSpeed() const { return returnSpeed_; }

  int rows() const { return feet_.empty() ? 0 : kRows; }  // fixed once the feet are added

  /// The hull of the last apply(): vertices counter-clockwise (x, y), count.
  int hullSize() const { return hullSize_; }
  const Eigen::Vector2d& hullVertex(int i) const { return hull_[static_cast<std::size_t>(i)]; }

  void apply(const ConstraintContext& c, QpProblem& p, int firstRow) noexcept {
    hullSize_ = 0;
    if (feet_.empty()) return;
    p.A.middleRows(firstRow, kRows).setZero();
    p.b.segment(firstRow, kRows).setZero();
    // The corners of each sole on the ground (in the ground plane, each pose computed once);
    // the support is the hull of the stance soles', the feet on the ground that of all.
    std::array<std::array<Eigen::Vector2d, 4>, kMaxFeet> soleCorners;
    std::array<int, kMaxFeet> resting{};
    for (std::size_t f = 0; f < feet_.size(); ++f) {
      if (!feet_[f].stance && !feet_[f].contact) continue;
      const Pose sole = feet_[f].sole.pose(c.model, c.data);
      resting[f] = feet_[f].sole.restingCorners(sole, soleCorners[f].data());
    }
    std::array<Eigen::Vector2d, 4 * kMaxFeet> points;
    const auto gather = [&](bool contactToo) {
      int n = 0;
      for (std::size_t f = 0; f < feet_.size(); ++f)
        if (feet_[f].stance || (contactToo && feet_[f].contact))
          for (std::size_t k = 0; k < 4 && static_cast<int>(k) < resting[f]; ++k)
            points[static_cast<std::size_t>(n++)] = soleCorners[f][k];
      return n;
    };
    const int stanceCorners = gather(false);
    hullSize_ = convexHull(points.data(), stanceCorners, hull_.data());
    const int groundCorners = gather(true);
    // Stance soles that rest on an edge only (a free-axis sole still being turned flat): the
    // CoM stays over all the feet on the ground until the edge is a sole.
    const bool onEdge = hullSize_ < 3 && stanceCorners > 0;
    if (onEdge) hullSize_ = convexHull(points.data(), groundCorners, hull_.data());
    if (hullSize_ < 3) return;  // no support (in flight): nothing to keep the CoM over
    const Vector3 com = centerOfMass(c.model, c.data);
    centerOfMassJacobian(c.model, c.data, jacobian_);
    writeRows(c, p, firstRow, hull_.data(), hullSize_, com);
    if (onEdge || groundCorners == stanceCorners) return;  // the ground's hull is this one
    std::array<Eigen::Vector2d, 4 * kMaxFeet + 1> outer;
    const int size = convexHull(points.data(), groundCorners, outer.data());
    writeRows(c, p, firstRow + kMaxEdges, outer.data(), size, com);
  }

 private:
  struct Foot {
    Sole sole;
    bool stance, contact = false;
  };

  /// One row per hull edge: n·J_com,xy ν ≤ max((d − margin − n·c)/dt, −v).
  void writeRows(const ConstraintContext& c, QpProblem& p, int firstRow,
                 const Eigen::Vector2d* hull, int size, const Vector3& com) const noexcept {
    const double inverseDt = 1.0 / c.dt;
    for (int e = 0; e < size; ++e) {
      Eigen::Vector2d normal;
      double d;
      if (!hullEdge(hull, size, e, normal, d)) continue;
      p.A.row(firstRow + e) = normal.x() * jacobian_.row(0) + normal.y() * jacobian_.row(1);
      p.b[firstRow + e] =
          std::max((d - margin_ - normal.dot(com.head<2>())) * inverseDt, -returnSpeed_);
    }
  }

  FrameNames frames_;
  std::vector<Foot> feet_;
  double margin_ = 0.01;
  double returnSpeed_ = std::numeric_limits<double>::infinity();
  Eigen::MatrixXd jacobian_;
  std::array<Eigen::Vector2d, 4 * kMaxFeet + 1> hull_{};  // convexHull needs n + 1
  int hullSize_ = 0;
};
static_assert(RetargetingConstraint<CenterOfMassSupport>);

}  // namespace retarget
