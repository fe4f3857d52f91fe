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
// could make the rows infeasible, and then relaxed. The linearisation's drift of a step is
// second order in it and repeats while the body moves on as it did: each held sole's target
// velocity subtracts the drift the step before left (measured against where its rows put it),
// so that a stance sole does not jitter by it while a leg swings fast — on a leg with six
// joints or more (with fewer, the rows' span leans on the base and the other foot, which a
// compensation may leave), and not after a step whose rows the QP could not hold
// (rowsRelaxed: the sole then did not do what the rows asked).
//
// A sole with a free axis (setFreeAxis: an ankle that pitches and does not roll, say; see
// sole_free_axis.hpp) cannot be held flat by its ankle, only by turning the whole leg. While
// another foot is down it may rest on an edge: its rotation about the free axis is not held
// (five equality rows), and once it has turned beyond kEdgeTurn it rolls about its lowest edge
// along that axis, whose middle is held where the flat sole would have it, with the opposite
// edge's corners kept above the ground (two inequality rows). Nearer level it turns about its
// centre, its lowest corner held on the ground, so that it may roll either way. A free-axis
// sole alone on the ground, or one the host holds flat (setHeldFlat: the foot the CoM is to be
// over alone, since an edge is no support), is turned flat about that edge.
//
// Rows, fixed at construction: per foot 6 equality rows (held phases; 0·ν = 0 in swing) and 4
// inequality rows (swing, or an edge's corners; 0·ν ≤ 0 otherwise).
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
  // rad: a free-axis sole turned further than this about its free axis rolls about an edge
  static constexpr double kEdgeTurn = 0.01;
  static constexpr double kFlattenRate = 1.0;  // rad/s: a free-axis sole turned flat off an edge

  enum class Phase { Landing, Down, Lifting, Swing };

  explicit FootContact(const Model& model) : frames_(model) {
    jacobian_.setZero(6, model.nv());
    for (const Frame& frame : model.frames()) {
      int joints = 0;
      for (int b = frame.body; b > 0; b = model.body(b).parent)
        joints += model.body(b).type != JointType::Fixed;
      jointsAbove_.push_back(joints);
    }
  }

  /// Adds a foot: its sole frame (a URDF link whose origin is on the sole, z along the leg, or
  /// `offset` from it: the sole's centre in the frame) and the sole's rectangle, length × width
  /// (m). Feet are added at set-up, before the retargeter is built from this constraint.
  /// Returns the foot's index. Starts in stance.
  int addFoot(const std::string& soleFrame, double length, double width,
              const Vector3& offset = Vector3::Zero()) {
    const int frame = frames_.index(soleFrame, "FootContact");
    Foot foot;
    foot.sole = Sole::make(frame, soleFrame, length, width, offset, "FootContact");
    foot.compensated = jointsAbove_[static_cast<std::size_t>(frame)] >= 6;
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
  /// The axis sole `foot` may turn about while another foot is down (None: held flat, the
  /// default; soleFreeAxis() finds it from the model). Set-up; false for an unknown index.
  bool setFreeAxis(int foot, SoleFreeAxis axis) noexcept {
    if (foot < 0 || foot >= footCount()) return false;
    feet_[static_cast<std::size_t>(foot)].sole.free = axis;
    return true;
  }
  /// Whether a free-axis sole is held flat even while another foot is down (per tick; false by
  /// default; false for an unknown index).
  bool setHeldFlat(int foot, bool flat) noexcept {
    if (foot < 0 || foot >= footCount()) return false;
    feet_[static_cast<std::size_t>(foot)].heldFlat = flat;
    return true;
  }
  const Sole& sole(int foot) const { return feet_[static_cast<std::size_t>(foot)].sole; }

  /// Turns an anchored foot's anchor by `angle` (rad) about the vertical through the sole's
  /// centre: a stance foot that pivots, which the correction then follows at its speed cap.
  /// False (nothing done) for an unknown index or a foot not anchored.
  bool turnAnchor(int foot, double angle) noexcept {
    if (foot < 0 || foot >= footCount() || !std::isfinite(angle)) return false;
    Foot& f = feet_[static_cast<std::size_t>(foot)];
    if (!f.stance || !f.anchored) return false;
    f.anchor.R = axisAngle(Vector3::UnitZ(), angle) * f.anchor.R;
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

  /// The last step held or dropped these rows (constraint.hpp): what the soles did is not what
  /// the rows asked, so no drift is told from it.
  void rowsRelaxed() noexcept {
    for (Foot& foot : feet_) foot.predicted.valid = false;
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
    int held = 0;  // feet on the ground or at it: another lets a free-axis sole rest on an edge
    for (const Foot& foot : feet_) {
      down += foot.phase == Phase::Down;
      held += foot.phase != Phase::Swing;
    }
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
      if (foot.phase == Phase::Swing) {
        foot.predicted.valid = false;
        swingRows(foot, sole, c.dt, p, row);
      } else
        heldRows(foot, sole, K, c.dt, down > (foot.phase == Phase::Down), held > 1, p, equality,
                 row);
    }
  }

 private:
  // m: a lifting sole this close below kClearance is in the air (the correction approaches its
  // target geometrically)
  static constexpr double kClearanceSlack = 1e-4;
  static constexpr double kGroundedSlack = 1e-4;  // m: a sole down this close to z = 0 is on it
  // The largest drift of one step compensated (m, rad): beyond, the sole was moved by more than
  // the linearisation (rows relaxed, or a posture set from outside)
  static constexpr double kMaxDrift = 1e-3, kMaxTurnDrift = 0.01;

  struct Foot {
    Sole sole;
    bool stance = true, anchored = false, heldFlat = false;
    Phase phase = Phase::Landing;
    bool grounded = false;  // down, level and on the ground at the last step's start
    double lifting = 0.0;   // s since the lift-off
    Pose anchor;
    // Six joints or more between the base and the sole: the leg moves the sole in 6-D by
    // itself. With fewer, the rows' rank leans on the base and the other foot, and a drift
    // compensation outside their span made the rows infeasible (a 5-joint leg held flat).
    bool compensated = true;
    // Held: where the last step's rows put the sole's held point and orientation, to tell the
    // linearisation's drift on the next step.
    struct Prediction {
      bool valid = false;
      bool relaxed = false;             // the free-axis turn was left out
      Vector3 pivot = Vector3::Zero();  // the held point, in the sole frame
      Vector3 at = Vector3::Zero();     // where the rows put it (world)
      Matrix3 R = Matrix3::Identity();  // and the sole's orientation
      double dt = 0.0;
    } predicted;
  };

  /// Landing, down or lifting: the sole's 6-D velocity held to its target's correction (5-D
  /// for a free-axis sole that may rest on an edge, with 2 inequality rows on the other edge).
  /// `othersDown`: another foot bears the weight (else a landing sole pivots on its lowest
  /// corner: a robot with no foot down has nothing else to stand on); `othersHeld`: another
  /// foot is on the ground or at it (a free-axis sole may then rest on an edge).
  void heldRows(Foot& foot, const Pose& sole, double K, double dt, bool othersDown, bool othersHeld,
                QpProblem& p, int equality, int row) noexcept {
    const Sole& s = foot.sole;
    const bool freeAxis = s.free != SoleFreeAxis::None;
    const bool relaxed = freeAxis && othersHeld && !foot.heldFlat;
    const Vector3 axis = s.free == SoleFreeAxis::Pitch ? Vector3::UnitY() : Vector3::UnitX();
    if (!foot.anchored) foot.anchor.R = flatFacing(sole);
    // The sole's turn about its free axis from the anchor's orientation; the orientation held:
    // the anchor's, turned as far for a sole that may rest on an edge.
    double turn = 0.0;
    if (freeAxis) {
      const Eigen::Quaterniond q(Matrix3(foot.anchor.R.transpose() * sole.R));
      turn = 2.0 * std::atan2(q.vec().dot(axis), q.w());
    }
    const Matrix3 held = relaxed ? Matrix3(foot.anchor.R * axisAngle(axis, turn)) : foot.anchor.R;
    // The point held still: the centre, or the middle of the lowest edge along the free axis
    // when the sole has turned about it beyond kEdgeTurn (it rolls about that edge).
    Vector3 pivot = Vector3::Zero();
    if (freeAxis && std::abs(turn) > kEdgeTurn) {
      const Vector3 across = Vector3::UnitX() + Vector3::UnitY() - axis;
      const double half = 0.5 * (s.free == SoleFreeAxis::Pitch ? s.length : s.width);
      pivot = ((sole.R * across).z() > 0.0 ? -half : half) * across;
    }
    const Vector3 pivotAt = sole.p + sole.R * pivot;
    if (!foot.anchored) {  // flat on the ground where the pivot is, facing where it faces
      foot.anchor.p = pivotAt - foot.anchor.R * pivot;
      foot.anchor.p.z() = 0.0;
      foot.anchored = true;
    }
    const double lowest = s.lowestCorner(sole);
    const double tilt = std::acos(std::clamp(held.col(2).dot(sole.R.col(2)), -1.0, 1.0));
    if (foot.phase == Phase::Landing && (tilt <= kLevel || !othersDown)) foot.phase = Phase::Down;
    foot.grounded =
        foot.phase == Phase::Down && tilt <= kLevel && std::abs(lowest) <= kGroundedSlack;
    // The pivot's height that puts the lowest corner at the phase's height.
    Vector3 target = foot.anchor.p + foot.anchor.R * pivot;
    target.z() = std::max(0.0, pivotAt.z() - lowest);
    if (foot.phase == Phase::Landing) target.z() += kHover;  // turned flat just above the ground
    if (foot.phase == Phase::Lifting) target.z() += kClearance;
    // The drift the linearisation left on the last step, expected again on this one (the
    // body moves on much as it did): compensated, so that the sole stays where it is held
    // instead of jittering by it (measured in docs/balance.md).
    Vector3 drift = Vector3::Zero(), turnDrift = Vector3::Zero();
    const Foot::Prediction& last = foot.predicted;
    if (foot.compensated && last.valid && last.pivot == pivot && last.dt > 0.0) {
      const double scale = (dt / last.dt) * (dt / last.dt);  // drift ∝ dt²
      drift = scale * (pivotAt - last.at);
      turnDrift = scale * log(sole.R * last.R.transpose());
      if (drift.norm() > kMaxDrift) drift.setZero();  // no linearisation's: a relaxed step, or
      if (turnDrift.norm() > kMaxTurnDrift || relaxed || last.relaxed)  // moved outside
        turnDrift.setZero();  // (a relaxed sole's turn is free: nothing predicted)
    }
    Eigen::Matrix<double, 6, 1> y;
    y.head<3>() = K * (target - pivotAt) - drift / dt;
    const double speed = y.head<3>().norm();
    if (speed > maxSpeed_) y.head<3>() *= maxSpeed_ / speed;
    p.C.middleRows<3>(equality) = jacobian_.topRows<3>();
    if (!pivot.isZero())
      p.C.middleRows<3>(equality).noalias() -= hat(sole.R * pivot) * jacobian_.bottomRows<3>();
    const Vector3 rotation = K * log(held * sole.R.transpose()) - turnDrift / dt;
    if (relaxed) {  // the turn about the free axis left out: the other two axes' rows
      const Vector3 u = sole.R * (Vector3::UnitX() + Vector3::UnitY() - axis), w = sole.R.col(2);
      y[3] = u.dot(rotation);
      y[4] = w.dot(rotation);
      y[5] = 0.0;
      const double turnRate = y.segment<2>(3).norm();
      if (turnRate > maxTurnRate_) y.segment<2>(3) *= maxTurnRate_ / turnRate;
      p.C.row(equality + 3) = u.transpose() * jacobian_.bottomRows<3>();
      p.C.row(equality + 4) = w.transpose() * jacobian_.bottomRows<3>();
    } else {
      // A free-axis sole is turned flat by the whole leg: at a pace the body can follow.
      const double cap = freeAxis ? kFlattenRate : maxTurnRate_;
      y.tail<3>() = rotation;
      const double turnRate = rotation.norm();
      if (turnRate > cap) y.tail<3>() *= cap / turnRate;
      p.C.middleRows<3>(equality + 3) = jacobian_.bottomRows<3>();
    }
    p.d.segment<6>(equality) = y;
    // Where the rows put the sole after the step (ω applied in the world: R ← exp(ω dt) R).
    foot.predicted = {
        true, relaxed, pivot, pivotAt + dt * y.head<3>(), exp(dt * y.tail<3>()) * sole.R, dt};
    if (pivot.isZero()) return;
    // On an edge: the opposite edge's corners stay above the ground after the step.
    int k = 0;
    for (int c = 0; c < 4; ++c) {
      const Vector3 r = s.cornerOffset(sole, c);
      if ((sole.R.transpose() * r).dot(pivot) > 0.0) continue;  // on the pivot's edge
      p.A.row(row + k) = -(jacobian_.row(2) + r.y() * jacobian_.row(3) - r.x() * jacobian_.row(4));
      p.b[row + k] = (sole.p.z() + r.z()) / dt;
      ++k;
    }
  }

  /// Flat, facing where the sole's x axis points.
  static Matrix3 flatFacing(const Pose& sole) {
    const Vector3 x = sole.R.col(0);
    return axisAngle(Vector3::UnitZ(), std::atan2(x.y(), x.x()));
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
  std::vector<int> jointsAbove_;  // per frame: the moving joints between it and the base
  std::vector<Foot> feet_;
  double gain_ = std::numeric_limits<double>::infinity();
  double maxSpeed_ = 0.25, maxTurnRate_ = 3.0;  // m/s, rad/s: the correction's caps
  Eigen::MatrixXd jacobian_;                    // the sole centre's, 6 × nv (linear; angular)
};
static_assert(RetargetingConstraint<FootContact>);

}  // namespace retarget
