#pragma once
// FootContact: feet that bear weight neither slide nor sink, and stay flat; feet in the air
// keep clear of the ground and come down level (design.md §2.4; the ground is the world's
// z = 0 plane).
//
// A foot goes through four phases. setStance(true) starts a landing, setStance(false) a
// lift-off; the rest follows from where the sole is.
//  - landing: anchored where it was at touchdown, its sole origin at (x₀, y₀) and its
//    orientation flat with the touchdown yaw. It is turned flat with its lowest corner held
//    kHover above the ground, then put down: no corner touches the ground while the sole is
//    tilted, and none slides along it;
//  - down: held at the anchor, (x₀, y₀, 0), flat;
//  - lifting: held at the anchor's x, y and orientation while it rises, until its lowest corner
//    is kClearance up (or kLiftTimeout has passed): a foot does not drag a corner as it leaves;
//  - swing: its corners keep kClearance above the ground, and a funnel levels it as it comes
//    down: each corner's height over kClearance is at least (1 − kFunnel) times the centre's.
//    For a sole of half-length a, that bounds its tilt by sin θ ≤ kFunnel (h − kClearance) / a,
//    which tends to level as the sole nears the ground. A swing foot below the funnel (just
//    lifted, or set free there) is asked to climb into it at the correction's speed cap.
// In the three held phases the sole's 6-D velocity J_sole ν is held to the drift correction
// y = K (target − current) — position error for the linear part, the rotation vector
// log(R_anchor R_soleᵀ) for the angular part — as six equality rows J ν = y (as pairs of
// inequalities they were degenerate, and the active set rediscovered them every tick: on Atlas
// walking at 480 Hz a pair cycled to the iteration limit). The gain is deadbeat by default
// (K = 1/dt: the linearisation's drift of each step is undone by the next), and the correction
// speed is capped (0.25 m/s, 1 rad/s), so that a foot that touched down tilted or above the
// ground is put down at a pace the joint velocity limits allow — a correction in one step
// could make the rows infeasible, and then relaxed.
//
// Rows, fixed at construction: per foot 6 equality rows (held phases; 0·ν = 0 in swing) and 4
// inequality rows (swing; 0·ν ≤ 0 otherwise).
// setStance() and release() are noexcept, per tick; a foot that becomes a stance foot is
// anchored on the next step.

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
  static constexpr int kEqualityRowsPerFoot = 6;  // the held sole's 6-D velocity
  // m: a swing sole's corners keep this high (above a 2 mm band that counts as down, with
  // room for the linearisation's drift)
  static constexpr double kClearance = 0.005;
  static constexpr double kHover = 0.0035;     // m: a landing sole's lowest corner while tilted
  static constexpr double kLevel = 0.005;      // rad: tilt under which a landing sole is put down
  static constexpr double kFunnel = 0.5;       // the swing funnel's slope (see above)
  static constexpr double kLiftTimeout = 0.2;  // s: a lift-off held longer goes to swing

  enum class Phase { Landing, Down, Lifting, Swing };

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

  /// Stance (true: a landing, unless the foot is landing or down already) or swing (false: a
  /// lift-off, unless it is in the air already), from the next step on. False for an unknown
  /// index.
  bool setStance(int foot, bool stance) noexcept {
    if (foot < 0 || foot >= static_cast<int>(feet_.size())) return false;
    Foot& f = feet_[static_cast<std::size_t>(foot)];
    if (stance && !f.stance) {  // touchdown: anchored where it is
      f.anchored = false;
      f.phase = Phase::Landing;
    } else if (!stance && f.stance) {  // lift-off: held where it is while it rises
      f.phase = Phase::Lifting;
      f.lifting = 0.0;
    }
    f.stance = stance;
    return true;
  }
  /// Swing at once, with no lift-off: for a posture solved afresh, where the foot is held
  /// nowhere (false for an unknown index).
  bool release(int foot) noexcept {
    if (!setStance(foot, false)) return false;
    feet_[static_cast<std::size_t>(foot)].phase = Phase::Swing;
    return true;
  }
  /// Whether the foot was down, level and on the ground when the last step began (false for
  /// an unknown index).
  bool grounded(int foot) const {
    return foot >= 0 && foot < footCount() && feet_[static_cast<std::size_t>(foot)].grounded;
  }
  /// The foot's phase (Swing for an unknown index).
  Phase phase(int foot) const {
    return foot >= 0 && foot < footCount() ? feet_[static_cast<std::size_t>(foot)].phase
                                           : Phase::Swing;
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
    int down = 0;  // feet that bear the weight while a landing one is levelled in the air
    for (const Foot& foot : feet_) down += foot.phase == Phase::Down;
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
      foot.grounded = false;
      if (foot.phase == Phase::Lifting) {
        foot.lifting += c.dt;
        if (foot.lifting > kLiftTimeout ||
            foot.sole.lowestCorner(sole) >= kClearance - kClearanceSlack)
          foot.phase = Phase::Swing;
      }
      if (foot.phase == Phase::Swing)
        swingRows(foot, sole, c.dt, p, row);
      else
        heldRows(foot, sole, K, down > (foot.phase == Phase::Down), p, equality);
    }
  }

 private:
  // m: a lifting sole this close below kClearance is in the air (the correction approaches its
  // target geometrically)
  static constexpr double kClearanceSlack = 1e-4;
  static constexpr double kGroundedSlack = 1e-4;  // m: a sole down this close to z = 0 is on it

  struct Foot {
    Sole sole;
    bool stance = true, anchored = false;
    Phase phase = Phase::Landing;
    bool grounded = false;  // down, level and on the ground at the last step's start
    double lifting = 0.0;   // s since the lift-off
    Pose anchor;
  };

  /// Landing, down or lifting: the sole's 6-D velocity held to its target's correction.
  /// `othersDown`: another foot bears the weight (else a landing sole pivots on its lowest
  /// corner: a robot with no foot down has nothing else to stand on).
  void heldRows(Foot& foot, const Pose& sole, double K, bool othersDown, QpProblem& p,
                int equality) noexcept {
    if (!foot.anchored) {  // flat on the ground, where it is, facing where it faces
      const Vector3 x = sole.R.col(0);
      foot.anchor.R = axisAngle(Vector3::UnitZ(), std::atan2(x.y(), x.x()));
      foot.anchor.p = Vector3(sole.p.x(), sole.p.y(), 0.0);
      foot.anchored = true;
    }
    // The centre's height that puts the lowest corner at `corner` (flat: the centre at it).
    const double centreOverLowest = sole.p.z() - foot.sole.lowestCorner(sole);
    const double tilt = std::acos(std::clamp(sole.R(2, 2), -1.0, 1.0));
    if (foot.phase == Phase::Landing && (tilt <= kLevel || !othersDown)) foot.phase = Phase::Down;
    foot.grounded = foot.phase == Phase::Down && tilt <= kLevel &&
                    std::abs(foot.sole.lowestCorner(sole)) <= kGroundedSlack;
    Vector3 target = foot.anchor.p;
    switch (foot.phase) {
      case Phase::Landing:  // turned flat in the air, its lowest corner just above the ground
        target.z() = centreOverLowest + kHover;
        break;
      case Phase::Lifting:
        target.z() = centreOverLowest + kClearance;
        break;
      default:  // down: the lowest corner on the ground (flat: the centre at 0), not in it
        target.z() = std::max(0.0, centreOverLowest);
    }
    Eigen::Matrix<double, 6, 1> y;
    y.head<3>() = K * (target - sole.p);
    y.tail<3>() = K * log(foot.anchor.R * sole.R.transpose());
    const double speed = y.head<3>().norm(), turn = y.tail<3>().norm();
    if (speed > maxSpeed_) y.head<3>() *= maxSpeed_ / speed;
    if (turn > maxTurnRate_) y.tail<3>() *= maxTurnRate_ / turn;
    p.C.middleRows<6>(equality) = jacobian_;
    p.d.segment<6>(equality) = y;
  }

  /// Swing: per corner g = z − (1 − kFunnel) h − kFunnel kClearance ≥ 0 after the step (h the
  /// centre's height); a corner below it climbs at kFunnel times the speed cap.
  void swingRows(const Foot& foot, const Pose& sole, double dt, QpProblem& p,
                 int row) const noexcept {
    const double h = sole.p.z();
    for (int k = 0; k < 4; ++k) {
      // A corner r from the centre rises at v_z + (ω × r)_z = v_z + r_y ω_x − r_x ω_y; g at
      // kFunnel v_z + r_y ω_x − r_x ω_y.
      const Vector3 r = foot.sole.cornerOffset(sole, k);
      const double g = h + r.z() - (1.0 - kFunnel) * h - kFunnel * kClearance;
      p.A.row(row + k) =
          -(kFunnel * jacobian_.row(2) + r.y() * jacobian_.row(3) - r.x() * jacobian_.row(4));
      p.b[row + k] = g >= 0.0 ? g / dt : std::max(g / dt, -kFunnel * maxSpeed_);
    }
  }

  FrameNames frames_;
  std::vector<Foot> feet_;
  double gain_ = std::numeric_limits<double>::infinity();
  double maxSpeed_ = 0.25, maxTurnRate_ = 3.0;  // m/s, rad/s: the correction's caps
  Eigen::MatrixXd jacobian_;                    // the sole centre's, 6 × nv (linear; angular)
};
static_assert(RetargetingConstraint<FootContact>);

}  // namespace retarget
