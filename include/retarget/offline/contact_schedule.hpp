#pragma once
// ContactSchedule: which robot feet are on the ground, and which the centre of mass must be
// over, given which feet of the person bear weight. The person's schedule cannot be taken as
// is: a person shifts the weight onto the other foot before lifting one, but the robot's CoM
// is elsewhere (other proportions, other masses), so at the person's lift-off it is rarely
// over the remaining foot, and the support constraint then cannot hold.
//
// What the schedule does, per foot and per tick:
//  - touchdown follows the person at once (FootContact then puts the sole flat on the ground);
//  - a lift-off waits for the weight: the foot stays on the ground, no longer counted for the
//    CoM, until the CoM is over the remaining feet (by `clearance`), then lifts; a foot held
//    longer than `maxHold` lifts anyway (the hold is counted);
//  - with a preview (offline, where the person's schedule is known ahead), a foot whose
//    lift-off is due within the preview stops counting for the CoM at once, so that the weight
//    moves while both feet are down and the lift-off is usually not delayed at all.
// The last foot on the ground stays there until another touches down (however long), and
// always counts for the CoM (there is nowhere else to move it). A foot in contact that is not
// on the ground yet (put down in the air: FootContact is bringing it down) is landing: it
// neither supports the CoM nor lets another foot lift until it is down.
//
// Outputs: contact(i) for FootContact::setStance, support(i) for
// CenterOfMassSupport::setStance, onGround(i) for CenterOfMassSupport::setContact. Pair with
// CenterOfMassSupport::setReturnSpeed, so that the CoM moves over at a bounded speed instead of in
// one step. update() is noexcept and allocates nothing.

#include <Eigen/Core>
#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <string>

#include "retarget/constraints/support_polygon.hpp"
#include "retarget/core/error.hpp"

namespace retarget {

struct ContactScheduleOptions {
  double clearance = 0.005;  // m: how far inside the remaining support the CoM must be to lift
  // s: a lift-off waits at most this long for the weight (the last foot's waits however long)
  double maxHold = 1.0;
};

class ContactSchedule {
 public:
  static constexpr int kMaxFeet = 4;
  using Corners = std::array<Eigen::Vector2d, 4>;  // a sole's corners in the ground plane

  explicit ContactSchedule(int feet, ContactScheduleOptions options = {})
      : feet_(feet), options_(options) {
    if (feet < 0 || feet > kMaxFeet)
      throw Error("ContactSchedule: between 0 and " + std::to_string(kMaxFeet) + " feet");
    if (!(options.clearance >= 0.0) || !(options.maxHold >= 0.0))
      throw Error("ContactSchedule: clearance and maxHold must be >= 0");
  }

  /// One tick of dt (s): `personStance[i]` whether the person's foot i bears weight,
  /// `liftingSoon[i]` whether its lift-off is due within the preview (nullptr: no preview),
  /// `com` the robot's CoM in the ground plane and `soles[i]` the robot soles' corners, at the
  /// posture the next step starts from; `grounded[i]` whether sole i is on the ground (nullptr:
  /// all are). A foot in contact but not yet grounded is landing: FootContact is putting it
  /// down, and until it is there it neither supports the CoM nor lets another foot lift.
  void update(const bool* personStance, const bool* liftingSoon, const Eigen::Vector2d& com,
              const Corners* soles, double dt, const bool* grounded = nullptr) noexcept {
    held_ = 0;
    for (int i = 0; i < feet_; ++i)
      grounded_[static_cast<std::size_t>(i)] = grounded == nullptr || grounded[i];
    for (int i = 0; i < feet_; ++i) {
      const std::size_t k = static_cast<std::size_t>(i);
      if (personStance[i]) {
        contact_[k] = true;
        holding_[k] = 0.0;
        continue;
      }
      if (!contact_[k]) continue;
      // The person lifted foot i: lift the robot's when the CoM is over the other feet. The
      // last foot on the ground waits for another to touch down (a robot does not fly: the
      // person's flight phases, a jump or what a fast push-off looks like in the data, are
      // bridged on that foot).
      const bool others = anyOtherOnGround(i);
      const double clearance =
          others ? clearanceInside([&](int j) { return j != i && onGround(j); }, com, soles) : 0.0;
      if (others && (clearance >= options_.clearance || holding_[k] >= options_.maxHold)) {
        if (clearance < options_.clearance) ++forcedLiftOffs_;
        contact_[k] = false;
        holding_[k] = 0.0;
        continue;
      }
      if (holding_[k] == 0.0) ++delayedLiftOffs_;
      holding_[k] += dt;
      longestHold_ = std::max(longestHold_, holding_[k]);
      ++held_;
    }
    // The CoM's support: feet on the ground that bear the person's weight and are not about to
    // lift; if none, those that bear the person's weight; if none (the person in the air), the
    // foot on the ground the CoM is most over, so that the weight goes somewhere and the others
    // can lift.
    int supporting = 0;
    for (int pass = 0; pass < 2 && supporting == 0; ++pass)
      for (int i = 0; i < feet_; ++i) {
        const std::size_t k = static_cast<std::size_t>(i);
        const bool soon = pass == 0 && liftingSoon && liftingSoon[i];
        support_[k] = onGround(i) && personStance[i] && !soon;
        supporting += support_[k];
      }
    if (supporting == 0) {
      int best = -1;
      double bestClearance = -std::numeric_limits<double>::infinity();
      for (int i = 0; i < feet_; ++i) {
        if (!onGround(i)) continue;
        const double c = clearanceInside([i](int j) { return j == i; }, com, soles);
        if (best < 0 || c > bestClearance) {
          best = i;
          bestClearance = c;
        }
      }
      if (best >= 0) support_[static_cast<std::size_t>(best)] = true;
    }
  }

  bool contact(int foot) const { return contact_[static_cast<std::size_t>(foot)]; }
  /// In contact and on the ground: what bears the robot's weight (the support polygon's feet).
  bool onGround(int foot) const {
    return contact_[static_cast<std::size_t>(foot)] && grounded_[static_cast<std::size_t>(foot)];
  }
  bool support(int foot) const { return support_[static_cast<std::size_t>(foot)]; }
  /// Feet held on the ground in the last update, waiting for the weight.
  int held() const { return held_; }
  /// Lift-offs delayed so far, lifted before the CoM was over (after maxHold), longest hold (s).
  long delayedLiftOffs() const { return delayedLiftOffs_; }
  long forcedLiftOffs() const { return forcedLiftOffs_; }
  double longestHold() const { return longestHold_; }

 private:
  bool anyOtherOnGround(int foot) const {
    for (int j = 0; j < feet_; ++j)
      if (j != foot && onGround(j)) return true;
    return false;
  }

  /// The CoM's clearance inside the hull of the soles `include(j)` selects.
  template <class Include>
  double clearanceInside(Include include, const Eigen::Vector2d& com, const Corners* soles) const {
    std::array<Eigen::Vector2d, 4 * kMaxFeet> points;
    std::array<Eigen::Vector2d, 4 * kMaxFeet + 1> hull;
    int n = 0;
    for (int j = 0; j < feet_; ++j)
      if (include(j))
        for (const Eigen::Vector2d& c : soles[j]) points[static_cast<std::size_t>(n++)] = c;
    const int size = convexHull(points.data(), n, hull.data());
    return hullClearance(hull.data(), size, com);
  }

  int feet_;
  ContactScheduleOptions options_;
  std::array<bool, kMaxFeet> contact_{true, true, true, true}, support_{true, true, true, true};
  std::array<bool, kMaxFeet> grounded_{true, true, true, true};
  std::array<double, kMaxFeet> holding_{};
  int held_ = 0;
  long delayedLiftOffs_ = 0, forcedLiftOffs_ = 0;
  double longestHold_ = 0.0;
};

}  // namespace retarget
