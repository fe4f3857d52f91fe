#pragma once
// ContactSchedule: which robot feet are on the ground, and which the centre of mass must be
// over, given which feet of the person bear weight. The person's schedule cannot be taken as
// is: a person shifts the weight onto the other foot before lifting one, but the robot's CoM
// is elsewhere (other proportions, other masses), so at the person's lift-off it is rarely
// over the remaining foot, and the support constraint then cannot hold.
//
// What the schedule does, per foot and per tick:
//  - touchdown follows the person at once (FootContact then puts the sole flat on the ground),
//    but while the host says the feet are across each other where the person's are on their
//    sides (`feetCrossed`), a swing foot stays in the air while another foot is on
//    the ground, for `maxLandingHold` at most: landed across, a foot held down with the other
//    can no longer part from it (the held count too);
//  - a lift-off waits for the weight: the foot stays on the ground, no longer counted for the
//    CoM, until the CoM is over the remaining feet (by `clearance`), then lifts; a foot held
//    longer than `maxHold` lifts anyway (the hold is counted). Without `waitForWeight`
//    (contacts without balance) it lifts at once if another foot is on the ground;
//  - with a preview (offline, where the person's schedule is known ahead), a foot whose
//    lift-off is due within the preview stops counting for the CoM at once, so that the weight
//    moves while both feet are down and the lift-off is usually not delayed at all.
//  - a step to turn: a foot held on the ground keeps the heading it landed with, while the
//    person's may pivot on theirs (turning in place, or a step the robot could not take because
//    its weight was elsewhere); once the foot's target heading is `turnStart` away from its
//    own, and the other feet are down and bear the person's weight too, it steps: it stops
//    counting for the CoM, lifts when the CoM is over the others (as above), turns in the air
//    and lands once within `turnEnd` of its target heading (or after `turnTimeout`). What it
//    could not reach (a hip at its limit) is kept as the foot's residual, and the next step to
//    turn waits for `turnStart` beyond it, so that an unreachable heading is not stepped for
//    again and again. While it waits for the weight, the other foot lifting ends it (the foot
//    stays down); after `maxHold` it lifts anyway, as any lift-off.
//  - a step to part: feet held down across each other where the person's are on their sides
//    (`feetCrossed`: a foot that landed there after its wait, or two feet that crossed in a
//    turn) cannot part on the ground. Once they have been so for `partingDelay`, both bearing
//    the person's weight, the foot the CoM is least over steps as a step to turn does, and
//    lands once the feet are apart (or after turnTimeout). One that could not part them stops
//    the next until the feet are apart again.
//  - a pivot: a foot that bears the weight alone cannot step, and a person spinning on one foot
//    pivots on it, or turns in the air (a robot does not jump: the foot it stays on turns).
//    The robot's only foot on the ground, on the person's foot or with the person in the air (not
//    one held down through the person's swing of it), whose heading is `pivotStart` behind its
//    target (beyond what a hip's yaw takes up) turns on the ground at `pivotRate` until within
//    `turnEnd` (pivotTurn(i): this tick's turn, for FootContact::turnAnchor). Its corners then
//    travel on the ground: a pivot is measured as skating. `pivots` off: feet never turn on
//    the ground (the steps to turn stay).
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
#include "retarget/lie/so3.hpp"

namespace retarget {

struct ContactScheduleOptions {
  double clearance = 0.005;  // m: how far inside the remaining support the CoM must be to lift
  // s: a lift-off waits at most this long for the weight (the last foot's waits however long)
  double maxHold = 1.0;
  // s: a touchdown held back (feetCrossed) waits at most this long. A foot crossed 20 cm
  // over the other parts from it in 0.1 s at LimbOrder's 2 m/s.
  double maxLandingHold = 0.3;
  // A step to turn: starts at this heading error (rad), lands within turnEnd of the target, or
  // after turnTimeout (s) in the air.
  double turnStart = 25.0 * kPi / 180.0;
  double turnEnd = 5.0 * kPi / 180.0;
  double turnTimeout = 0.5;
  // s: how long feet stay down across each other (feetCrossed) before one steps to part them
  double partingDelay = 0.1;
  // rad. At 45° iCub pivoted (and skated 39 and 22 mm) on CMU 05_14_daz and 13_26, which it
  // follows without a pivot (0.2 mm) with 0.3° more error; on 131_03 Atlas's steps not Ok
  // went 1046 at 45°, 0 at 60°, 5 at 75° (iCub's 2), 1061 at 90°.
  double pivotStart = 60.0 * kPi / 180.0;
  double pivotRate = 3.0;  // rad/s
  bool pivots = true;
  // A lift-off waits for the weight (balance). Off (contacts without balance, no CoM to move):
  // a foot lifts as soon as another is on the ground; the last one still waits for a touchdown.
  bool waitForWeight = true;
};

class ContactSchedule {
 public:
  static constexpr int kMaxFeet = 4;
  using Corners = std::array<Eigen::Vector2d, 4>;  // a sole's corners in the ground plane
  /// Headings (rad), per foot: how far the sole is behind its target (the target's heading
  /// less the sole's), and how far the base's target is turned from the sole beyond their
  /// heading at the neutral posture (the twist the hip would have to take).
  struct Turns {
    std::array<double, kMaxFeet> feet{}, twist{};
  };

  explicit ContactSchedule(int feet, ContactScheduleOptions options = {})
      : feet_(feet), options_(options) {
    if (feet < 0 || feet > kMaxFeet)
      throw Error("ContactSchedule: between 0 and " + std::to_string(kMaxFeet) + " feet");
    if (!(options.clearance >= 0.0) || !(options.maxHold >= 0.0) ||
        !(options.maxLandingHold >= 0.0))
      throw Error("ContactSchedule: clearance, maxHold and maxLandingHold must be >= 0");
    if (!(options.turnEnd >= 0.0) || !(options.turnStart > options.turnEnd) ||
        !(options.turnTimeout >= 0.0) || !(options.pivotStart > options.turnEnd) ||
        !(options.pivotRate >= 0.0))
      throw Error(
          "ContactSchedule: expected 0 <= turnEnd < turnStart, turnEnd < pivotStart, and "
          "turnTimeout, pivotRate >= 0");
  }

  /// One tick of dt (s): `personStance[i]` whether the person's foot i bears weight,
  /// `liftingSoon[i]` whether its lift-off is due within the preview (nullptr: no preview),
  /// `com` the robot's CoM in the ground plane and `soles[i]` the robot soles' corners, at the
  /// posture the next step starts from; `grounded[i]` whether sole i is on the ground (nullptr:
  /// all are). A foot in contact but not yet grounded is landing: FootContact is putting it
  /// down, and until it is there it neither supports the CoM nor lets another foot lift.
  /// `turns` (nullptr: no steps to turn, no pivots): how far the feet are behind the person's
  /// headings. `feetCrossed`: the robot's feet are across each other where the person's are
  /// not (see the header).
  void update(const bool* personStance, const bool* liftingSoon, const Eigen::Vector2d& com,
              const Corners* soles, double dt, const bool* grounded = nullptr,
              const Turns* turns = nullptr, bool feetCrossed = false) noexcept {
    held_ = 0;
    for (int i = 0; i < feet_; ++i)
      grounded_[static_cast<std::size_t>(i)] = grounded == nullptr || grounded[i];
    if (turns) updateTurnSteps(personStance, turns->feet.data(), dt);
    if (turns) updatePartingSteps(personStance, feetCrossed, com, soles, dt);
    for (int i = 0; i < feet_; ++i) {
      const std::size_t k = static_cast<std::size_t>(i);
      if (personStance[i] && !turning_[k]) {
        if (!contact_[k] && feetCrossed && anyOtherOnGround(i) &&
            landingHold_[k] < options_.maxLandingHold) {
          if (landingHold_[k] == 0.0) ++delayedTouchdowns_;
          landingHold_[k] += dt;
          continue;
        }
        contact_[k] = true;
        holding_[k] = 0.0;
        landingHold_[k] = 0.0;
        continue;
      }
      landingHold_[k] = 0.0;
      if (!contact_[k]) continue;
      // The person lifted foot i: lift the robot's when the CoM is over the other feet. The
      // last foot on the ground waits for another to touch down (a robot does not fly: the
      // person's flight phases, a jump or what a fast push-off looks like in the data, are
      // bridged on that foot).
      const bool others = anyOtherOnGround(i);
      const double clearance =
          !others ? 0.0
          : options_.waitForWeight
              ? clearanceInside([&](int j) { return j != i && onGround(j); }, com, soles)
              : std::numeric_limits<double>::infinity();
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
    // lift; if none and the feet are across each other, those not stepping (the step parts
    // them, which the person's next lift-off of the other foot must not hold up: on CMU
    // 10_02_daz a foot stepping to turn waited 0.8 s, crossed over the other, for a weight
    // that stayed between the feet; taken on every step, iCub on 131_03 left 552 steps not
    // Ok against 0); then those that bear the person's weight; if none (the person in the
    // air), the foot on the ground the CoM is most over, so that the weight goes somewhere and
    // the others can lift.
    int supporting = 0;
    for (int pass = 0; pass < 3 && supporting == 0; ++pass)
      for (int i = 0; i < feet_; ++i) {
        const std::size_t k = static_cast<std::size_t>(i);
        const bool soon = (pass == 0 && liftingSoon && liftingSoon[i]) ||
                          (turning_[k] && (pass == 0 || (pass == 1 && feetCrossed)));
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
    if (turns && options_.pivots) updatePivots(personStance, *turns, dt);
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
  /// Touchdowns held back (feetCrossed) so far.
  long delayedTouchdowns() const { return delayedTouchdowns_; }
  long forcedLiftOffs() const { return forcedLiftOffs_; }
  double longestHold() const { return longestHold_; }
  /// Whether foot i is stepping to turn, and the steps to turn taken so far.
  bool turning(int foot) const { return turning_[static_cast<std::size_t>(foot)]; }
  long turnSteps() const { return turnSteps_; }
  /// Steps taken to part feet held down across each other, so far.
  long partingSteps() const { return partingSteps_; }
  /// The turn (rad) foot i pivots by on this tick (0 unless it pivots), and the pivots so far.
  double pivotTurn(int foot) const { return pivotTurn_[static_cast<std::size_t>(foot)]; }
  long pivots() const { return pivots_; }

 private:
  /// Starts and ends the steps to turn (see the header).
  void updateTurnSteps(const bool* personStance, const double* turns, double dt) noexcept {
    for (int i = 0; i < feet_; ++i) {
      const std::size_t k = static_cast<std::size_t>(i);
      if (parting_[k]) continue;  // a step to part (updatePartingSteps)
      const double turn = std::isfinite(turns[i]) ? turns[i] : 0.0;
      bool othersDown = false, othersFree = true;  // another foot to stand on, none turning
      for (int j = 0; j < feet_; ++j) {
        if (j == i) continue;
        othersDown = othersDown || (onGround(j) && personStance[j]);
        othersFree = othersFree && !turning_[static_cast<std::size_t>(j)];
      }
      if (turning_[k]) {
        if (!personStance[i]) {
          turning_[k] = false;  // the person lifts it too: theirs now
        } else if (!contact_[k]) {
          inAir_[k] += dt;
        } else if (!othersDown) {  // the other foot lifts before this one could: stays (and
          turning_[k] = false;     // steps when there is another foot to stand on again)
        }
        if (!turning_[k] || contact_[k]) continue;  // the person's step, or waiting for weight
        if (std::abs(turn) <= options_.turnEnd || inAir_[k] >= options_.turnTimeout) {
          turning_[k] = false;  // lands on the next update
          residual_[k] = std::abs(turn) <= options_.turnEnd ? 0.0 : turn;
        }
        continue;
      }
      if (!personStance[i]) residual_[k] = 0.0;  // the person's own step: a fresh heading
      if (!personStance[i] || !onGround(i) || std::abs(turn - residual_[k]) < options_.turnStart)
        continue;
      if (othersDown && othersFree) {
        turning_[k] = true;
        inAir_[k] = 0.0;
        ++turnSteps_;
      }
    }
  }

  /// Starts and ends the steps to part crossed feet (see the header).
  void updatePartingSteps(const bool* personStance, bool crossed, const Eigen::Vector2d& com,
                          const Corners* soles, double dt) noexcept {
    if (!crossed) partingFailed_ = false;
    for (int i = 0; i < feet_; ++i) {
      const std::size_t k = static_cast<std::size_t>(i);
      if (!parting_[k]) continue;
      bool othersDown = false;
      for (int j = 0; j < feet_; ++j)
        othersDown = othersDown || (j != i && onGround(j) && personStance[j]);
      // The person lifts this foot (their step now), or the other before this one could lift.
      if (!personStance[i] || (contact_[k] && !othersDown)) {
        parting_[k] = turning_[k] = false;
        continue;
      }
      if (contact_[k]) continue;  // waiting for the weight
      inAir_[k] += dt;
      if (!crossed || inAir_[k] >= options_.turnTimeout) {
        partingFailed_ = crossed;
        parting_[k] = turning_[k] = false;  // lands on this update
      }
    }
    crossedFor_ = crossed ? crossedFor_ + dt : 0.0;
    if (feet_ < 2 || !crossed || partingFailed_ || crossedFor_ < options_.partingDelay) return;
    int step = -1;
    double least = std::numeric_limits<double>::infinity();
    for (int i = 0; i < feet_; ++i) {
      const std::size_t k = static_cast<std::size_t>(i);
      if (!onGround(i) || !personStance[i] || turning_[k]) return;
      const double c = clearanceInside([i](int j) { return j == i; }, com, soles);
      if (c < least) {
        least = c;
        step = i;
      }
    }
    if (step < 0) return;
    parting_[std::size_t(step)] = turning_[std::size_t(step)] = true;
    inAir_[std::size_t(step)] = 0.0;
    crossedFor_ = 0.0;
    ++partingSteps_;
  }

  /// Starts, steps and ends the pivots (see the header).
  void updatePivots(const bool* personStance, const Turns& turns, double dt) noexcept {
    bool personDown = false;
    for (int j = 0; j < feet_; ++j) personDown = personDown || personStance[j];
    for (int i = 0; i < feet_; ++i) {
      const std::size_t k = static_cast<std::size_t>(i);
      pivotTurn_[k] = 0.0;
      // The robot's only foot on the ground (two feet pivoting each about its own centre
      // twist the legs across each other: Atlas on 131_03 crossed its feet on 217 frames), on
      // the person's foot or with the person in the air (not held down through the person's
      // swing of that foot, whose turns in the air are no pivot).
      bool alone = onGround(i) && !turning_[k] && (personStance[i] || !personDown);
      for (int j = 0; j < feet_; ++j) alone = alone && (j == i || !onGround(j));
      // On the person's foot, towards its heading; with the person in the air, towards the
      // base's, once the hip would twist beyond pivotStart (a leg swung round in a jump turns
      // that foot's target, not the body).
      const double lag = personStance[i] ? turns.feet[k] : turns.twist[k];
      const double turn = std::isfinite(lag) ? lag : 0.0;
      if (!alone || std::abs(turn) <= options_.turnEnd) {
        pivoting_[k] = false;
        continue;
      }
      if (!pivoting_[k] && std::abs(turn - residual_[k]) >= options_.pivotStart) {
        pivoting_[k] = true;
        ++pivots_;
      }
      if (!pivoting_[k]) continue;
      const double most = options_.pivotRate * dt;
      pivotTurn_[k] = std::clamp(turn, -most, most);
      residual_[k] = 0.0;
    }
  }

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
  std::array<double, kMaxFeet> landingHold_{};  // s a touchdown has been held back
  std::array<bool, kMaxFeet> turning_{};        // stepping to turn
  std::array<double, kMaxFeet> inAir_{};        // s in the air on a step to turn
  std::array<double, kMaxFeet> residual_{};     // rad: the heading a step to turn left unreached
  long turnSteps_ = 0;
  std::array<bool, kMaxFeet> parting_{};  // stepping to part crossed feet (turning_ too)
  double crossedFor_ = 0.0;               // s the feet have been across each other
  bool partingFailed_ = false;            // a step to part left them crossed
  long partingSteps_ = 0;
  std::array<bool, kMaxFeet> pivoting_{};
  std::array<double, kMaxFeet> pivotTurn_{};  // rad: this tick's
  long pivots_ = 0;
  int held_ = 0;
  long delayedLiftOffs_ = 0, forcedLiftOffs_ = 0, delayedTouchdowns_ = 0;
  double longestHold_ = 0.0;
};

}  // namespace retarget
