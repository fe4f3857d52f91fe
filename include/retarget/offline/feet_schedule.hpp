#pragma once
// Which feet are on the ground, frame by frame, in the offline loop: the person's (the whole
// take first, so that a preview can look ahead), then the robot's, which with balance follows
// the person through a ContactSchedule (a lift-off waits for the weight) and otherwise as it is.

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
/// foot at frame 0), and liftingSoon[k][i] (it does and lifts within `preview` seconds).
struct PersonStance {
  std::vector<FeetFlags> stance, liftingSoon;
};

/// MVNX contacts when the file has them for two feet, else height (above the lower foot) and
/// speed (StanceDetector).
inline PersonStance personStance(const Motion& motion, const MappingFile& file,
                                 const std::array<int, StanceDetector::kMaxFeet>& footSegments,
                                 int feet, double preview) {
  const std::size_t frames = motion.frames.size();
  PersonStance p{std::vector<FeetFlags>(frames, FeetFlags{true, true, true, true}),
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
  for (int i = 0; i < feet; ++i) {
    double nextLiftOff = std::numeric_limits<double>::infinity();
    for (std::size_t k = frames; k-- > 0;) {
      const bool stance = p.stance[k][std::size_t(i)];
      if (!stance) nextLiftOff = motion.frames[k].time;
      p.liftingSoon[k][std::size_t(i)] = stance && nextLiftOff - motion.frames[k].time <= preview;
    }
  }
  return p;
}

/// The robot's feet: with a schedule (balance), a lift-off waits for the weight; else the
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
  /// no step to turn for that foot).
  template <class R>
  void update(std::size_t k, const R& rt, Data& data, const std::vector<Sole>& soles,
              const std::array<int, StanceDetector::kMaxFeet>& footLinks, double interval) {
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
    schedule_.update(person_.stance[k].data(), person_.liftingSoon[k].data(), com.head<2>(),
                     corners_.data(), interval, grounded.data(), &turns);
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
