#pragma once
// FootContact: feet that bear weight neither slide nor sink, and stay flat; feet in the air
// never go below the ground (design.md §2.4; the ground is the world's z = 0 plane).
//
// A stance foot is anchored where it touched down: its sole origin at (x₀, y₀, 0) and its
// orientation flat with the touchdown yaw. Its sole's 6-D velocity J_sole ν is then held to the
// drift correction y = K (anchor − current) — position error for the linear part, the
// rotation vector log(R_anchor R_soleᵀ) for the angular part — as six equality rows J ν = y
// (as pairs of inequalities they were degenerate, and the active set rediscovered them every
// tick: on Atlas walking at 480 Hz a pair cycled to the iteration limit). The gain is deadbeat by
// default (K = 1/dt: the linearisation's drift of each step is undone by the next), and the
// correction speed is capped (0.25 m/s, 1 rad/s), so that a foot that touched down tilted or above
// the ground is put flat on it at a pace the joint velocity limits allow — a correction in one step
// could make the rows infeasible, and then relaxed.
// A swing foot's sole corners keep z + J_z ν dt ≥ 0: it may land, not sink.
//
// Rows, fixed at construction: per foot 6 equality rows (stance; 0·ν = 0 in swing) and 4
// inequality rows (swing; 0·ν ≤ 0 in stance).
// setStance() is noexcept, per tick; a foot that becomes a stance foot is anchored on the
// next step.

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include "retarget/constraints/constraint.hpp"
#include "retarget/constraints/support_polygon.hpp"
#include "retarget/core/error.hpp"
#include "retarget/kinematics/jacobian.hpp"
#include "retarget/lie/so3.hpp"

namespace retarget {

class FootContact {
 public:
  static constexpr bool needsRows = true;
  static constexpr int kRowsPerFoot = 4;          // inequalities: the swing sole's corners
  static constexpr int kEqualityRowsPerFoot = 6;  // the stance sole's 6-D velocity

  explicit FootContact(const Model& model) : frames_(model) { jacobian_.setZero(6, model.nv()); }

  /// Adds a foot: its sole frame (a URDF link whose origin is on the sole, z along the leg, or
  /// `offset` from it: the sole's centre in the frame) and the sole's rectangle, length × width
  /// (m). Feet are added at set-up, before the retargeter is built from this constraint.
  /// Returns the foot's index. Starts in stance.
  int addFoot(const std::string& soleFrame, double length, double width,
              const Vector3& offset = Vector3::Zero()) {
    const int frame = frames_.index(soleFrame, "FootContact");
    Foot foot;
    foot.sole = Sole::make(frame, soleFrame, length, width, offset, "FootContact");
    feet_.push_back(foot);
    return static_cast<int>(feet_.size()) - 1;
  }

  /// Stance (true) or swing, from the next step on. False for an unknown index.
  bool setStance(int foot, bool stance) noexcept {
    if (foot < 0 || foot >= static_cast<int>(feet_.size())) return false;
    Foot& f = feet_[static_cast<std::size_t>(foot)];
    if (stance && !f.stance) f.anchored = false;  // touchdown: anchor where it is
    f.stance = stance;
    return true;
  }
  /// Whether foot `foot` is in stance; false for an unknown index.
  bool stance(int foot) const {
    return foot >= 0 && foot < footCount() && feet_[static_cast<std::size_t>(foot)].stance;
  }
  int footCount() const { return static_cast<int>(feet_.size()); }

  /// Drift-correction gain K (1/s, > 0; capped at 1/dt; default 1/dt).
  void setGain(double gain) {
    if (!(gain > 0.0)) throw Error("FootContact: gain must be > 0");
    gain_ = gain;
  }

  /// Where stance foot `foot` is held (world; z = 0).
  const Pose& anchor(int foot) const { return feet_[static_cast<std::size_t>(foot)].anchor; }

  int rows() const { return kRowsPerFoot * static_cast<int>(feet_.size()); }
  int equalityRows() const { return kEqualityRowsPerFoot * static_cast<int>(feet_.size()); }

  void apply(const ConstraintContext& c, QpProblem& p, int firstRow,
             int firstEqualityRow) noexcept {
    p.A.middleRows(firstRow, rows()).setZero();
    p.b.segment(firstRow, rows()).setZero();
    p.C.middleRows(firstEqualityRow, equalityRows()).setZero();
    p.d.segment(firstEqualityRow, equalityRows()).setZero();
    const double K = std::min(gain_, 1.0 / c.dt);
    for (std::size_t i = 0; i < feet_.size(); ++i) {
      Foot& foot = feet_[i];
      const int row = firstRow + kRowsPerFoot * static_cast<int>(i);
      const int equality = firstEqualityRow + kEqualityRowsPerFoot * static_cast<int>(i);
      const Pose sole = foot.sole.pose(c.model, c.data);
      // The sole centre's 6-D Jacobian: the frame's, its linear part moved to the centre
      // (v + ω × R offset).
      frameJacobian(c.model, c.data, foot.sole.frame, jacobian_);
      if (!foot.sole.offset.isZero())
        jacobian_.topRows<3>().noalias() -=
            hat(sole.R * foot.sole.offset) * jacobian_.bottomRows<3>();
      if (foot.stance) {
        if (!foot.anchored) {  // flat on the ground, where it is, facing where it faces
          const Vector3 x = sole.R.col(0);
          foot.anchor.R = axisAngle(Vector3::UnitZ(), std::atan2(x.y(), x.x()));
          foot.anchor.p = Vector3(sole.p.x(), sole.p.y(), 0.0);
          foot.anchored = true;
        }
        // While a foot that touched down tilted is turned flat, its centre is held as high as
        // keeps its lowest corner on the ground (not in it); flat, that height is 0.
        Vector3 target = foot.anchor.p;
        target.z() = std::max(0.0, sole.p.z() - foot.sole.lowestCorner(sole));
        Eigen::Matrix<double, 6, 1> y;
        y.head<3>() = K * (target - sole.p);
        y.tail<3>() = K * log(foot.anchor.R * sole.R.transpose());
        const double speed = y.head<3>().norm(), turn = y.tail<3>().norm();
        if (speed > maxSpeed_) y.head<3>() *= maxSpeed_ / speed;
        if (turn > maxTurnRate_) y.tail<3>() *= maxTurnRate_ / turn;
        p.C.middleRows<6>(equality) = jacobian_;
        p.d.segment<6>(equality) = y;
      } else {  // swing: no corner below the ground after the step
        for (int k = 0; k < 4; ++k) {
          // A corner r from the centre rises at v_z + (ω × r)_z = v_z + r_y ω_x − r_x ω_y.
          const Vector3 r = foot.sole.cornerOffset(sole, k);
          p.A.row(row + k) =
              -(jacobian_.row(2) + r.y() * jacobian_.row(3) - r.x() * jacobian_.row(4));
          p.b[row + k] = (sole.p.z() + r.z()) / c.dt;
        }
      }
    }
  }

 private:
  struct Foot {
    Sole sole;
    bool stance = true, anchored = false;
    Pose anchor;
  };

  FrameNames frames_;
  std::vector<Foot> feet_;
  double gain_ = std::numeric_limits<double>::infinity();
  double maxSpeed_ = 0.25, maxTurnRate_ = 1.0;  // m/s, rad/s: the correction's caps
  Eigen::MatrixXd jacobian_;                    // the sole centre's, 6 × nv (linear; angular)
};
static_assert(RetargetingConstraint<FootContact>);

}  // namespace retarget
