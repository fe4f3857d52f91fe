#pragma once
// The offline loop's figures, measured from what it writes: link errors, frames on a joint
// limit, frames faster than a velocity limit, and (when the mapping names the feet) the
// physical plausibility of each written posture. An observer: it reads the output, never
// changes it. Add a figure here (a member of RetargetingSummary and its lines in observe()).

#include <Eigen/Core>
#include <algorithm>
#include <array>
#include <cmath>
#include <vector>

#include "retarget/constraints/support_polygon.hpp"
#include "retarget/kinematics/center_of_mass.hpp"
#include "retarget/kinematics/forward_kinematics.hpp"
#include "retarget/offline/feet_schedule.hpp"
#include "retarget/offline/options.hpp"

namespace retarget {

class MotionMetrics {
 public:
  MotionMetrics(const Model& model, const std::vector<Sole>& soles, int links,
                RetargetingSummary& summary)
      : model_(model),
        data_(model),
        soles_(soles),
        sum_(summary),
        wasStance_(soles.size(), 0),
        touchdown_(soles.size(), Vector3::Zero()) {
    sum_.feet = !soles.empty();
    sum_.errorSum.assign(links, 0.0);
    sum_.errorMax.assign(links, 0.0);
    sum_.limitContacts.assign(model.variableCount(), 0);
  }

  /// The frame about to be observed was solved afresh (a recovered jump, marked in the output):
  /// the step into it is a discontinuity, not counted against the velocity limits, and stance
  /// phases start again from the next frame, so that it is not counted as a stance foot's slip.
  void solvedAfresh() {
    std::fill(wasStance_.begin(), wasStance_.end(), 0);
    afresh_ = true;
  }

  /// Frame k as written: the base pose, the joints s, the link errors (rad), the velocity
  /// limits and the interval since frame k − 1 (unused at k = 0), the feet's stance.
  void observe(std::size_t k, const Pose& base, const Eigen::VectorXd& s,
               const Eigen::VectorXd& errors, const Eigen::VectorXd& velocityLimits,
               double interval, const RobotFeet& feet) {
    for (int i = 0; i < errors.size(); ++i) {
      sum_.errorSum[i] += errors[i];
      sum_.errorMax[i] = std::max(sum_.errorMax[i], errors[i]);
    }
    if (k > 0 && !afresh_) {
      bool exceeded = false;
      for (int v = 0; v < model_.variableCount(); ++v)
        exceeded = exceeded || std::abs(s[v] - previous_[v]) >
                                   velocityLimits[v] * interval * (1 + 1e-9) + 1e-12;
      sum_.velocityExceeded += exceeded;
    }
    previous_ = s;
    afresh_ = false;
    for (int v = 0; v < model_.variableCount(); ++v)
      sum_.limitContacts[v] += model_.variable(v).limits.touches(s[v]);
    if (!soles_.empty()) observeFeet(k, base, s, feet);
  }

 private:
  /// CoM over the stance soles' hull, slip within a stance phase, the deepest corner.
  void observeFeet(std::size_t k, const Pose& base, const Eigen::VectorXd& s,
                   const RobotFeet& feet) {
    forwardKinematics(model_, data_, base, s);
    const Vector3 com = centerOfMass(model_, data_);
    std::array<Eigen::Vector2d, 4 * StanceDetector::kMaxFeet> corners;
    std::array<Eigen::Vector2d, 4 * StanceDetector::kMaxFeet + 1> hull;
    int n = 0;
    for (std::size_t i = 0; i < soles_.size(); ++i) {
      const Sole& foot = soles_[i];
      const Pose sole = foot.pose(model_, data_);
      sum_.worstPenetration = std::max(sum_.worstPenetration, -foot.lowestCorner(sole));
      const bool stance = k > 0 ? feet.stance(k, int(i)) : true;
      if (stance) {
        if (!wasStance_[i]) touchdown_[i] = sole.p;
        sum_.worstSlip = std::max(sum_.worstSlip, std::hypot(sole.p.x() - touchdown_[i].x(),
                                                             sole.p.y() - touchdown_[i].y()));
        for (int c = 0; c < 4; ++c) {
          const Vector3 q = foot.corner(sole, c);
          corners[std::size_t(n++)] = Eigen::Vector2d(q.x(), q.y());
        }
      }
      wasStance_[i] = stance;
    }
    if (n > 0) {
      ++sum_.supportedFrames;
      const int size = convexHull(corners.data(), n, hull.data());
      sum_.comInside += insideHull(hull.data(), size, Eigen::Vector2d(com.x(), com.y()));
    }
  }

  const Model& model_;
  Data data_;
  const std::vector<Sole>& soles_;
  RetargetingSummary& sum_;
  Eigen::VectorXd previous_;
  bool afresh_ = false;  // the frame observed next was solved afresh
  std::vector<char> wasStance_;
  std::vector<Vector3> touchdown_;
};

}  // namespace retarget
