#pragma once
// LimbOrder: a left limb's end stays on the left of the right one's (hands, feet), along the
// robot's lateral axis (from the right hip to the left, horizontal), while the host says the
// person's are not crossed (setOrdered, per tick). Orientation tracking alone does not keep
// them apart: a robot whose arms are shorter than the person's crosses its hands where the
// person's pass close in front of the body, and one whose hips do not spread as the person's
// crosses its feet.
//
// One row per pair, with d = Δp·y the ends' separation (Δp = p_left − p_right) and ḋ = g ν its
// rate: g = yᵀ ΔJ + Δpᵀ (I − y yᵀ) P ΔJ_hips / w, with ΔJ the ends' point Jacobians'
// difference, ΔJ_hips the hips', w the hips' horizontal distance and P the horizontal
// projection (the second term is the axis turning with the hips: hands 30 cm ahead of them
// move 5 mm across per 1° of turn, whichever way the ends themselves move):
//
//   −g ν ≤ max(ξ (d − margin) / dt, −v),
//
// a velocity damper: the ends approach by at most the fraction ξ of what is left of the gap per
// step, so that the step's linearisation error (arms turning by a tenth of a radian in a step
// move the hands along arcs, not lines) is taken up before the margin, not past it. Ends
// already closer (or crossed) part at the return speed v at most, as the joint velocity limits
// allow, rather than in one step. A pair the person crosses, or one not ordered by the host,
// writes 0·ν ≤ 0.
//
// Rows, fixed at construction: kMaxPairs when a pair was added, else none (and then a
// TreeOrDense retargeter keeps the tree path).

#include <Eigen/Core>
#include <algorithm>
#include <array>
#include <cmath>
#include <string>

#include "retarget/constraints/constraint.hpp"
#include "retarget/core/error.hpp"
#include "retarget/kinematics/forward_kinematics.hpp"
#include "retarget/kinematics/jacobian.hpp"

namespace retarget {

class LimbOrder {
 public:
  static constexpr bool needsRows = true;
  static constexpr int kMaxPairs = 2;
  static constexpr double kMargin = 0.01;      // m: the ends' least separation, by default
  static constexpr double kReturnSpeed = 2.0;  // m/s: how fast ends closer than that part
  static constexpr double kDamping = 0.5;      // ξ: the share of the gap one step may close

  /// No pair: no rows.
  LimbOrder() = default;

  /// The lateral axis: from the right hip frame's origin to the left's (names as in messages).
  LimbOrder(const Model& model, const std::string& leftHip, const std::string& rightHip)
      : hips_{frameOf(model, leftHip), frameOf(model, rightHip)},
        jacobian_(3, model.nv()),
        other_(3, model.nv()),
        hipJacobian_(3, model.nv()),
        row_(model.nv()) {}

  /// Adds a pair of ends (frames), ordered from the next tick on; returns its index. Set-up;
  /// throws on an unknown frame or beyond kMaxPairs.
  int addPair(const Model& model, const std::string& left, const std::string& right,
              double margin = kMargin) {
    if (hips_[0] < 0) throw Error("LimbOrder: give the hips before a pair");
    if (count_ == kMaxPairs)
      throw Error("LimbOrder: at most " + std::to_string(kMaxPairs) + " pairs");
    if (!(margin >= 0.0) || !std::isfinite(margin))
      throw Error("LimbOrder: a pair's margin must be finite and >= 0 (m)");
    pairs_[static_cast<std::size_t>(count_)] = {frameOf(model, left), frameOf(model, right), true,
                                                0.0, margin};
    return count_++;
  }
  int pairCount() const { return count_; }

  /// Whether pair `i` is kept in order from the next step on: the host's answer to "are the
  /// person's ends uncrossed?" (per tick; false for an unknown index).
  bool setOrdered(int i, bool ordered) noexcept {
    if (i < 0 || i >= count_) return false;
    pairs_[static_cast<std::size_t>(i)].ordered = ordered;
    return true;
  }
  bool ordered(int i) const { return pairs_[static_cast<std::size_t>(i)].ordered; }
  /// Pair i's least separation (m; 0 for an unknown index).
  double margin(int i) const {
    return i >= 0 && i < count_ ? pairs_[static_cast<std::size_t>(i)].margin : 0.0;
  }
  /// Pair i's separation d (m; < 0: crossed) at the last step's start, ordered or not (0 for
  /// an unknown index or before the first step).
  double separation(int i) const {
    return i >= 0 && i < count_ ? pairs_[static_cast<std::size_t>(i)].separation : 0.0;
  }

  int rows() const { return count_ > 0 ? kMaxPairs : 0; }

  void apply(const ConstraintContext& c, QpProblem& p, int firstRow) noexcept {
    if (count_ == 0) return;
    p.A.middleRows(firstRow, kMaxPairs).setZero();
    p.b.segment(firstRow, kMaxPairs).setZero();
    const Vector3 hipLeft = origin(c, hips_[0]), hipRight = origin(c, hips_[1]);
    Vector3 lateral = hipLeft - hipRight;
    lateral.z() = 0.0;
    const double width = lateral.norm();
    if (!(width > 1e-9)) return;  // hips one above the other: no side to keep
    lateral /= width;
    bool hipsDone = false;  // ΔJ_hips, computed for the first ordered pair
    for (int i = 0; i < count_; ++i) {
      Pair& pair = pairs_[static_cast<std::size_t>(i)];
      pair.separation = (origin(c, pair.left) - origin(c, pair.right)).dot(lateral);
      if (!pair.ordered) continue;
      if (!hipsDone) {
        difference(c, hips_[0], hipLeft, hips_[1], hipRight, hipJacobian_);
        hipJacobian_.row(2).setZero();  // P: the axis is horizontal
        hipsDone = true;
      }
      const Vector3 left = origin(c, pair.left), right = origin(c, pair.right);
      difference(c, pair.left, left, pair.right, right, jacobian_);
      const Vector3 apart = left - right;
      const Vector3 across = (apart - lateral * lateral.dot(apart)) / width;  // (I − y yᵀ) Δp / w
      row_.noalias() = lateral.transpose() * jacobian_;
      row_.noalias() += across.transpose() * hipJacobian_;
      p.A.row(firstRow + i) = -row_;
      p.b[firstRow + i] =
          std::max(kDamping * (apart.dot(lateral) - pair.margin) / c.dt, -kReturnSpeed);
    }
  }

 private:
  struct Pair {
    int left = -1, right = -1;
    bool ordered = true;
    double separation = 0.0;  // m, at the last step's start
    double margin = kMargin;  // m
  };

  static int frameOf(const Model& model, const std::string& name) {
    return model.frameIndex(name);  // throws naming the frame
  }
  /// J = the point Jacobian of frame a's origin (at pa) minus frame b's (at pb).
  void difference(const ConstraintContext& c, int a, const Vector3& pa, int b, const Vector3& pb,
                  Eigen::MatrixXd& J) noexcept {
    pointJacobian(c.model, c.data, c.model.frame(a).body, pa, J);
    pointJacobian(c.model, c.data, c.model.frame(b).body, pb, other_);
    J -= other_;
  }
  static Vector3 origin(const ConstraintContext& c, int frame) {
    const Frame& f = c.model.frame(frame);
    return c.data.oMb[f.body].act(f.body_M_frame.p);
  }

  std::array<int, 2> hips_{-1, -1};
  std::array<Pair, kMaxPairs> pairs_{};
  int count_ = 0;
  Eigen::MatrixXd jacobian_, other_, hipJacobian_;  // 3 × nv, sized once
  Eigen::RowVectorXd row_;
};
static_assert(RetargetingConstraint<LimbOrder>);

}  // namespace retarget
