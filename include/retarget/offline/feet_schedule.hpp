#pragma once
// Which feet are on the ground, frame by frame, in the offline loop: the person's (the whole
// take first, so that a preview can look ahead), then the robot's, which with contacts follows
// the person through a ContactSchedule (a robot does not fly: the last foot down waits for a
// touchdown; with balance a lift-off also waits for the weight) and otherwise as it is.

#include <Eigen/Core>
#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <vector>

#include "retarget/constraints/center_of_mass_support.hpp"
#include "retarget/constraints/foot_contact.hpp"
#include "retarget/constraints/support_polygon.hpp"
#include "retarget/io/mapping.hpp"
#include "retarget/io/motion.hpp"
#include "retarget/kinematics/center_of_mass.hpp"
#include "retarget/kinematics/forward_kinematics.hpp"
#include "retarget/lie/so3.hpp"
#include "retarget/offline/contact_schedule.hpp"
#include "retarget/offline/stance_detector.hpp"

namespace retarget {

using FeetFlags = std::array<bool, StanceDetector::kMaxFeet>;

/// The person's feet over a whole take: stance[k][i] (foot i bears weight at frame k; every
/// foot at frame 0); scheduled[k][i], what the robot's schedule follows: the stance with the
/// person's flights bridged (below); liftingSoon[k][i] (scheduled, and lifts within `preview`
/// seconds).
///
/// A robot does not jump. Through a flight of the person (no foot down: a jump, a hop, a
/// running stride, a kick's skip) it stands on what it has, and where the person lands on
/// another foot than they left from, the robot's would touch down only at the person's landing
/// and then still have to move its weight over before the other foot could lift: on CMU
/// 10_02_daz (a skip onto the left foot, then a kick) iCub held its kicking foot on the ground
/// through the whole kick, 60–80° off on each of its leg's links. So the flight's last
/// seconds (FlightBridge) count as stance on the feet the person lands on: the robot's landing
/// foot comes down while the person is in the air, and the weight moves over as it lands.
struct PersonStance {
  std::vector<FeetFlags> stance, scheduled, liftingSoon;
  long bridgedFlights = 0;
};

/// How far `b` is turned from `a` about the vertical (rad, in [0, π]).
inline double headingTurn(const Quaternion& a, const Quaternion& b) {
  const Quaternion r = b * a.conjugate();
  return std::abs(std::remainder(2.0 * std::atan2(r.z(), r.w()), 2.0 * kPi));
}

/// When a flight of the person is bridged (PersonStance): over its last `window` seconds, if
/// it lands on a foot the person did not leave from, lasts between `shortest` and `longest`
/// seconds, and the person's base segment turns less than `turnLimit` in it.
struct FlightBridge {
  double window = 0.0;  // s (0: no flight is bridged)
  // s: the stance detector takes a walk's double support for a flight of 40–70 ms (CMU 02_01);
  // bridged, the landing foot was anchored short of where the person puts it (Atlas on 02_01,
  // 0.75° more error), while the robot already bridges those on the foot it leaves from.
  double shortest = 0.1;
  // s: no one is in the air longer (a 0.5 s flight is a 30 cm jump); what the detector takes for
  // a longer one is a foot moving fast near the ground (a dance step: CMU 05_14_daz, 0.85 s),
  // and the robot's foot put down early there landed across the other.
  double longest = 0.5;
  // rad: a person who turns in the air (a leap with a half turn: CMU 131_03, 70° and 141°) is
  // followed by a pivot on the foot the robot stays on (ContactSchedule); bridged, the landed
  // foot held the robot from turning (iCub on 131_03, 397 steps not Ok against 0).
  double turnLimit = 60.0 * kPi / 180.0;
  int baseSegment = -1;  // the person's base segment (-1: turns not measured)
};

/// The stance with the flights `bridge` selects bridged on the feet that land first after
/// them (a flight that the take ends in is left as it is); `count`, if given, is set to the
/// number bridged.
inline std::vector<FeetFlags> bridgeFlights(const std::vector<FeetFlags>& stance,
                                            const Motion& motion, int feet,
                                            const FlightBridge& bridge, long* count = nullptr) {
  if (count) *count = 0;
  std::vector<FeetFlags> bridged = stance;
  const auto down = [&](std::size_t k) {
    return std::any_of(stance[k].begin(), stance[k].begin() + feet, [](bool b) { return b; });
  };
  const int base = bridge.baseSegment;
  std::size_t k = 0;
  while (k < stance.size()) {
    if (down(k)) {
      ++k;
      continue;
    }
    std::size_t landing = k;  // the flight is [k, landing)
    while (landing < stance.size() && !down(landing)) ++landing;
    if (k == 0 || landing == stance.size()) {
      k = landing;
      continue;
    }
    const HumanFrame &before = motion.frames[k - 1], &after = motion.frames[landing];
    const bool turned = base >= 0 && base < before.segmentCount() && base < after.segmentCount() &&
                        headingTurn(before.orientations[std::size_t(base)],
                                    after.orientations[std::size_t(base)]) >= bridge.turnLimit;
    // Only a landing on a foot the person did not leave from: the robot is on those already.
    bool otherFoot = false;
    for (int i = 0; i < feet; ++i)
      otherFoot = otherFoot || (stance[landing][std::size_t(i)] && !stance[k - 1][std::size_t(i)]);
    const double duration = after.time - motion.frames[k].time;
    if (otherFoot && duration >= bridge.shortest && duration <= bridge.longest && !turned &&
        bridge.window > 0.0) {
      for (std::size_t j = k; j < landing; ++j)
        if (after.time - motion.frames[j].time <= bridge.window) bridged[j] = stance[landing];
      if (count) ++*count;
    }
    k = landing;
  }
  return bridged;
}

/// MVNX contacts when the file has them for two feet, else height (above the lower foot) and
/// speed (StanceDetector).
inline PersonStance personStance(const Motion& motion, const MappingFile& file,
                                 const std::array<int, StanceDetector::kMaxFeet>& footSegments,
                                 int feet, double preview, const FlightBridge& bridge = {}) {
  const std::size_t frames = motion.frames.size();
  PersonStance p{std::vector<FeetFlags>(frames, FeetFlags{true, true, true, true}),
                 {},
                 std::vector<FeetFlags>(frames, FeetFlags{})};
  StanceDetector detector(footSegments, feet);
  const bool mvnxContacts = !motion.footContacts.empty() && feet == 2;
  for (std::size_t k = 1; k < frames; ++k) {
    detector.update(motion.frames[k], motion.frames[k].time - motion.frames[k - 1].time);
    for (int i = 0; i < feet; ++i) {
      bool stance = detector.stance(i);
      if (mvnxContacts) {
        const auto& c = motion.footContacts[k];  // LeftHeel, LeftToe, RightHeel, RightToe
        const bool left = file.feet[std::size_t(i)].side == "left";
        stance = left ? (c[0] || c[1]) : (c[2] || c[3]);
      }
      p.stance[k][std::size_t(i)] = stance;
    }
  }
  p.scheduled = bridgeFlights(p.stance, motion, feet, bridge, &p.bridgedFlights);
  for (int i = 0; i < feet; ++i) {
    double nextLiftOff = std::numeric_limits<double>::infinity();
    for (std::size_t k = frames; k-- > 0;) {
      const bool stance = p.scheduled[k][std::size_t(i)];
      if (!stance) nextLiftOff = motion.frames[k].time;
      p.liftingSoon[k][std::size_t(i)] = stance && nextLiftOff - motion.frames[k].time <= preview;
    }
  }
  return p;
}

/// The robot's feet: with a schedule (contacts), the last foot down waits for a touchdown and,
/// with balance (ContactScheduleOptions::waitForWeight), a lift-off for the weight; else the
/// person's stance as it is.
class RobotFeet {
 public:
  // m: a sole whose corners are all this low is down (one corner down holds nothing up: it is
  // a landing or lifting sole, not support); one with a free axis, the corners of an edge
  static constexpr double kGrounded = 0.002;

  RobotFeet(const PersonStance& person, int feet, bool scheduled,
            ContactScheduleOptions options = {})
      : person_(person), feet_(feet), scheduled_(scheduled && feet > 0), schedule_(feet, options) {}

  /// Frame k's schedule from the robot's posture before the step (`rt`'s base and joints) and
  /// the feet's target headings (its last targets: of the frame before); `data` is a workspace,
  /// `footLinks[i]` the mapped link of foot i (its target gives the sole's heading; −1: none,
  /// no step to turn for that foot); `feetCrossed`, the robot's feet across each other where
  /// the person's are not (ContactSchedule::update).
  template <class R>
  void update(std::size_t k, const R& rt, Data& data, const std::vector<Sole>& soles,
              const std::array<int, StanceDetector::kMaxFeet>& footLinks, double interval,
              bool feetCrossed = false) {
    if (!scheduled_) return;
    const Model& model = rt.model();
    forwardKinematics(model, data, rt.basePose(), rt.jointPositions());
    const Vector3 com = centerOfMass(model, data);
    FeetFlags grounded{};
    ContactSchedule::Turns turns;
    for (int i = 0; i < feet_; ++i) {
      const Sole& foot = soles[std::size_t(i)];
      const Pose sole = foot.pose(model, data);
      ContactSchedule::Corners& corners = corners_[std::size_t(i)];
      const int resting = foot.restingCorners(sole, corners.data());
      for (int c = resting; c < 4; ++c) corners[std::size_t(c)] = corners[0];  // the same hull
      grounded[std::size_t(i)] = foot.rests(sole, kGrounded);
      const int link = footLinks[std::size_t(i)];
      if (link < 0) continue;
      // The sole where the link's target would put it: the link's target times the sole's
      // place on the link now.
      const Matrix3& linkR = updateFramePlacement(model, data, rt.linkFrame(link)).R;
      const Matrix3 target = rt.targetOrientation(link) * linkR.transpose() * sole.R;
      turns.feet[std::size_t(i)] = headingDifference(target, sole.R);
      const int base = rt.linkMap().headingLink;
      if (base < 0 || base >= rt.linkCount()) continue;
      // The base's heading from the sole's, against the first frame's (the neutral posture).
      const Matrix3& baseR = updateFramePlacement(model, data, rt.linkFrame(base)).R;
      if (!neutralTwistKnown_[std::size_t(i)]) {
        neutralTwist_[std::size_t(i)] = headingDifference(baseR, sole.R);
        neutralTwistKnown_[std::size_t(i)] = true;
      }
      turns.twist[std::size_t(i)] = std::remainder(
          headingDifference(rt.targetOrientation(base), sole.R) - neutralTwist_[std::size_t(i)],
          2.0 * kPi);
    }
    schedule_.update(person_.scheduled[k].data(), person_.liftingSoon[k].data(), com.head<2>(),
                     corners_.data(), interval, grounded.data(), &turns, feetCrossed);
  }

  /// The heading of `a`'s x axis less `b`'s, about the vertical, in (−π, π].
  static double headingDifference(const Matrix3& a, const Matrix3& b) {
    const Vector3 ax = a.col(0), bx = b.col(0);
    return std::remainder(std::atan2(ax.y(), ax.x()) - std::atan2(bx.y(), bx.x()), 2.0 * kPi);
  }

  bool scheduled() const { return scheduled_; }
  /// What the measurements and the CoM count as a foot on the ground: with the schedule, a foot
  /// in contact whose sole is down (a landing foot is not yet support) ...
  bool stance(std::size_t k, int foot) const {
    return scheduled_ ? schedule_.onGround(foot) : person_.stance[k][std::size_t(foot)];
  }
  /// ... while FootContact holds every foot in contact, landing ones too.
  bool contact(std::size_t k, int foot) const {
    return scheduled_ ? schedule_.contact(foot) : person_.stance[k][std::size_t(foot)];
  }
  /// Which feet the CoM must be over.
  bool support(std::size_t k, int foot) const {
    return scheduled_ ? schedule_.support(foot) : stance(k, foot);
  }

  /// Frame k's feet on the retargeter's FootContact and CenterOfMassSupport. A foot the CoM
  /// is to be over alone is held flat (an edge is no support).
  template <class R>
  void applyTo(R& rt, std::size_t k) const {
    int supporting = 0;
    for (int i = 0; i < feet_; ++i) supporting += support(k, i);
    for (int i = 0; i < feet_; ++i) {
      rt.template constraint<FootContact>().setHeldFlat(i, supporting == 1 && support(k, i));
      rt.template constraint<FootContact>().setStance(i, contact(k, i));
      if (scheduled_) rt.template constraint<FootContact>().turnAnchor(i, schedule_.pivotTurn(i));
      rt.template constraint<CenterOfMassSupport>().setStance(i, support(k, i));
      rt.template constraint<CenterOfMassSupport>().setContact(i, stance(k, i));
    }
  }

  const ContactSchedule& schedule() const { return schedule_; }

 private:
  const PersonStance& person_;
  int feet_;
  bool scheduled_;
  ContactSchedule schedule_;
  std::array<ContactSchedule::Corners, ContactSchedule::kMaxFeet> corners_{};
  // Per foot: the base's heading from the sole's at the first frame (rad)
  std::array<double, StanceDetector::kMaxFeet> neutralTwist_{};
  std::array<bool, StanceDetector::kMaxFeet> neutralTwistKnown_{};
};

}  // namespace retarget
