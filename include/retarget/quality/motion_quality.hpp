#pragma once
// The artefacts a person sees in a retargeted motion, measured from the written postures alone
// (forward kinematics of the base pose and joints, the person's frame beside it), whatever the
// contact schedule or the constraints believed: support, foot skating, stance tilt,
// penetration, crossed feet or hands, the base's height and tilt, joint velocity and
// acceleration spikes. Fed one frame at a time, from memory (`retarget run --metrics`) or from
// a joint CSV read back (io/joint_csv.hpp); the figures are the same. Definitions in
// docs/quality.md.

#include <Eigen/Core>
#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include "retarget/core/error.hpp"
#include "retarget/kinematics/center_of_mass.hpp"
#include "retarget/kinematics/forward_kinematics.hpp"
#include "retarget/quality/ground_support.hpp"
#include "retarget/retargeting/human_frame.hpp"
#include "retarget/retargeting/link_map.hpp"

namespace retarget {

/// What the figures are measured on: the soles, and for each side the robot frame and person
/// segment of the hip, the foot and the hand (−1 where the map has none), the base link and the
/// person's pelvis with the map's rotations between them, and the joints' velocity limits the
/// run enforced.
struct QualitySetup {
  struct Pair {
    int robotFrame = -1, segment = -1;
    bool valid() const { return robotFrame >= 0 && segment >= 0; }
  };
  std::vector<SoleRectangle> soles;
  std::array<Pair, 2> hips, feet, hands;  // [0] left, [1] right
  Pair pelvis;
  Matrix3 pelvis_H_R_R = Matrix3::Identity();
  Matrix3 robotWorld_R_humanWorld = Matrix3::Identity();
  // Per joint variable, the velocity limit the run enforced (a mapping's limits replace the
  // model's placeholders); empty: each joint's limit in the model, joints without one skipped.
  Eigen::VectorXd velocityLimits;

  /// From a resolved link map: the links that follow the canonical segments (LeftUpperLeg,
  /// RightFoot, LeftHand, Pelvis, ...), the soles given, and the enforced velocity limits.
  static QualitySetup from(const Model& model, const LinkMap& map, std::vector<SoleRectangle> soles,
                           Eigen::VectorXd velocityLimits = {}) {
    QualitySetup q;
    q.soles = std::move(soles);
    q.velocityLimits = std::move(velocityLimits);
    q.robotWorld_R_humanWorld = map.robotWorld_R_humanWorld;
    const auto find = [&](const std::string& segment, Matrix3* H_R_R = nullptr) {
      Pair p;
      if (const MappedLink* link = map.linkFollowing(segment)) {
        p = {model.findFrame(link->robotLink), link->segment};
        if (H_R_R) *H_R_R = link->H_R_R;
      }
      return p;
    };
    const char* sides[] = {"Left", "Right"};
    for (int s = 0; s < 2; ++s) {
      q.hips[s] = find(std::string(sides[s]) + "UpperLeg");
      q.feet[s] = find(std::string(sides[s]) + "Foot");
      q.hands[s] = find(std::string(sides[s]) + "Hand");
    }
    q.pelvis = find("Pelvis", &q.pelvis_H_R_R);
    return q;
  }
};

/// One written frame's figures.
struct FrameQuality {
  static constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
  double time = 0;
  int cornersDown = 0;     // sole corners within kGroundBand of z = 0
  bool supported = false;  // the CoM's ground projection over the corners down (with an area)
  double penetration = 0;  // m: the deepest corner below z = 0 (0 if none)
  double stanceTilt = 0;   // rad: the largest tilt of a sole that has a corner down
  double skateSpeed = 0;   // m/s: the fastest corner that was down on this frame and the last
  bool feetCrossed = false, handsCrossed = false;  // left on the right where the person's are not
  double baseHeight = kNaN;                        // m: the base origin over the lowest sole corner
  double baseTilt = kNaN;  // rad: the base's up axis against the person's pelvis's
  double speedRatio = 0;   // the largest |Δs/Δt| over its velocity limit, since the last frame
  bool accelerationSpike = false;  // a joint's velocity changed by more than its limit
  bool discontinuity = false;      // added as one: nothing measured from the frame before
};

/// A clip's figures (counts of frames; lengths in m, angles in rad).
struct ClipQuality {
  long frames = 0;
  long supported = 0;    // CoM over the corners down
  long flight = 0;       // no corner down: flying or fallen
  long pointOrEdge = 0;  // corners down that span no area
  double skate = 0;      // the longest horizontal travel of a corner while it stays down
  double skateSpeed = 0;
  long discontinuities = 0;  // frames added as a discontinuity (not measured across)
  double penetration = 0;
  double stanceTilt = 0;
  long feetCrossed = 0, handsCrossed = 0;
  double baseHeightMin = FrameQuality::kNaN, baseHeightMax = FrameQuality::kNaN;
  double baseTiltMax = 0, baseTiltMean = 0;
  long velocityExceeded = 0;  // frames with a joint faster than its limit since the last
  long accelerationSpikes = 0;
};

class MotionQuality {
 public:
  MotionQuality(const Model& model, QualitySetup setup)
      : model_(model),
        setup_(std::move(setup)),
        data_(model),
        down_(setup_.soles.size() * 4, 0),
        travel_(setup_.soles.size() * 4, 0.0),
        last_(setup_.soles.size() * 4, Vector3::Zero()) {
    if (setup_.velocityLimits.size() != 0 && setup_.velocityLimits.size() != model.variableCount())
      throw Error("MotionQuality: " + std::to_string(setup_.velocityLimits.size()) +
                  " velocity limits for robot '" + model.name() + "' with " +
                  std::to_string(model.variableCount()) + " joint variables");
  }

  /// Adds the frame written at `time`; `person` is the human frame it was retargeted from
  /// (its positions give the person's sides; without them nothing counts as crossed).
  /// `discontinuity`: the output jumps on this frame by design (a recovered jump of the
  /// recording, FrameEvents::recovered), so the figures between two frames (skating, joint
  /// speed and acceleration) start afresh here instead of measuring the jump.
  void add(double time, const Pose& base, const Eigen::VectorXd& joints, const HumanFrame& person,
           bool discontinuity = false) {
    if (discontinuity) {
      std::fill(down_.begin(), down_.end(), 0);
      previousJoints_.resize(0);
      previousVelocity_.resize(0);
      ++clip_.discontinuities;
    }
    FrameQuality f;
    f.time = time;
    f.discontinuity = discontinuity;
    forwardKinematics(model_, data_, base, joints);
    measureSoles(f);
    measureSides(f, person);
    measureBase(f, person);
    measureJoints(f, time, joints);
    frames_.push_back(f);
    accumulate(f);
  }

  const std::vector<FrameQuality>& frames() const { return frames_; }
  const ClipQuality& clip() const { return clip_; }
  bool hasSoles() const { return !setup_.soles.empty(); }

 private:
  Pose framePose(int frame) { return updateFramePlacement(model_, data_, frame); }

  void measureSoles(FrameQuality& f) {
    if (setup_.soles.empty()) return;
    const Vector3 com = centerOfMass(model_, data_);
    std::vector<Eigen::Vector2d>& down = scratch_;
    down.clear();
    double lowest = std::numeric_limits<double>::infinity();
    const double dt = frames_.empty() ? 0.0 : f.time - frames_.back().time;
    for (std::size_t s = 0; s < setup_.soles.size(); ++s) {
      const SoleRectangle& sole = setup_.soles[s];
      const Pose pose = framePose(sole.frame);
      const std::array<Vector3, 4> corners = sole.corners(pose);
      bool anyDown = false;
      for (std::size_t c = 0; c < 4; ++c) {
        const Vector3& q = corners[c];
        const std::size_t k = 4 * s + c;
        lowest = std::min(lowest, q.z());
        f.penetration = std::max(f.penetration, -q.z());
        const bool isDown = q.z() <= kGroundBand;
        if (isDown) {
          down.emplace_back(q.x(), q.y());
          anyDown = true;
          if (down_[k]) {  // stayed down: it travels
            const double step = std::hypot(q.x() - last_[k].x(), q.y() - last_[k].y());
            travel_[k] += step;
            clip_.skate = std::max(clip_.skate, travel_[k]);
            if (dt > 0) f.skateSpeed = std::max(f.skateSpeed, step / dt);
          } else {
            travel_[k] = 0.0;
          }
        }
        down_[k] = isDown;
        last_[k] = q;
      }
      if (anyDown)  // the sole's normal against the vertical
        f.stanceTilt = std::max(f.stanceTilt, angleBetweenVectors(pose.R.col(2), Vector3::UnitZ()));
    }
    f.cornersDown = static_cast<int>(down.size());
    f.supported = insideConvexHullOf(down, Eigen::Vector2d(com.x(), com.y()));
    if (!down.empty() && !spansArea(down)) ++clip_.pointOrEdge;
    f.baseHeight = data_.oMb[0].p.z() - lowest;
  }

  /// Left − right along the lateral axis (left hip − right hip, horizontal): < 0 is crossed.
  static bool crossed(const Vector3& left, const Vector3& right, const Vector3& hipLeft,
                      const Vector3& hipRight) {
    Vector3 lateral = hipLeft - hipRight;
    lateral.z() = 0;
    return (left - right).dot(lateral) < 0;
  }

  void measureSides(FrameQuality& f, const HumanFrame& person) {
    const auto& h = setup_.hips;
    if (!h[0].valid() || !h[1].valid()) return;
    const int segments = static_cast<int>(person.positions.size());
    const auto personHas = [&](const QualitySetup::Pair& p) { return p.segment < segments; };
    if (!personHas(h[0]) || !personHas(h[1])) return;
    const Vector3 robotHipL = framePose(h[0].robotFrame).p,
                  robotHipR = framePose(h[1].robotFrame).p;
    const Vector3& personHipL = person.positions[static_cast<std::size_t>(h[0].segment)];
    const Vector3& personHipR = person.positions[static_cast<std::size_t>(h[1].segment)];
    const auto check = [&](const std::array<QualitySetup::Pair, 2>& limb) {
      if (!limb[0].valid() || !limb[1].valid() || !personHas(limb[0]) || !personHas(limb[1]))
        return false;
      const bool robot = crossed(framePose(limb[0].robotFrame).p, framePose(limb[1].robotFrame).p,
                                 robotHipL, robotHipR);
      const bool human = crossed(person.positions[static_cast<std::size_t>(limb[0].segment)],
                                 person.positions[static_cast<std::size_t>(limb[1].segment)],
                                 personHipL, personHipR);
      return robot && !human;
    };
    f.feetCrossed = check(setup_.feet);
    f.handsCrossed = check(setup_.hands);
  }

  /// The person's pelvis orientation the robot's base link stands for, Wᵀ · I_R_R · H_R_Rᵀ,
  /// against the person's: the angle between their up axes (the heading left out).
  void measureBase(FrameQuality& f, const HumanFrame& person) {
    const QualitySetup::Pair& p = setup_.pelvis;
    if (!p.valid() || p.segment >= static_cast<int>(person.orientations.size())) return;
    const Matrix3 robot = setup_.robotWorld_R_humanWorld.transpose() * framePose(p.robotFrame).R *
                          setup_.pelvis_H_R_R.transpose();
    const Matrix3 human =
        person.orientations[static_cast<std::size_t>(p.segment)].normalized().toRotationMatrix();
    const Vector3 upRobot = robot.transpose().col(2), upHuman = human.transpose().col(2);
    f.baseTilt = angleBetweenVectors(upRobot, upHuman);
  }

  void measureJoints(FrameQuality& f, double time, const Eigen::VectorXd& joints) {
    const int n = model_.variableCount();
    if (!frames_.empty() && previousJoints_.size() == n) {
      const double dt = time - frames_.back().time;
      if (dt > 0) {
        const Eigen::VectorXd velocity = (joints - previousJoints_) / dt;
        for (int v = 0; v < n; ++v) {
          const double limit = setup_.velocityLimits.size() == n
                                   ? setup_.velocityLimits[v]
                                   : model_.variable(v).limits.velocity;
          if (!(limit > 0) || !std::isfinite(limit)) continue;
          f.speedRatio = std::max(f.speedRatio, std::abs(velocity[v]) / limit);
          if (previousVelocity_.size() == n && std::abs(velocity[v] - previousVelocity_[v]) > limit)
            f.accelerationSpike = true;
        }
        previousVelocity_ = velocity;
      }
    }
    previousJoints_ = joints;
  }

  void accumulate(const FrameQuality& f) {
    ClipQuality& c = clip_;
    ++c.frames;
    if (!setup_.soles.empty()) {
      c.supported += f.supported;
      c.flight += f.cornersDown == 0;
      c.skateSpeed = std::max(c.skateSpeed, f.skateSpeed);
      c.penetration = std::max(c.penetration, f.penetration);
      c.stanceTilt = std::max(c.stanceTilt, f.stanceTilt);
      c.baseHeightMin =
          std::isnan(c.baseHeightMin) ? f.baseHeight : std::min(c.baseHeightMin, f.baseHeight);
      c.baseHeightMax =
          std::isnan(c.baseHeightMax) ? f.baseHeight : std::max(c.baseHeightMax, f.baseHeight);
    }
    c.feetCrossed += f.feetCrossed;
    c.handsCrossed += f.handsCrossed;
    if (!std::isnan(f.baseTilt)) {
      c.baseTiltMax = std::max(c.baseTiltMax, f.baseTilt);
      tiltSum_ += f.baseTilt;
      ++tiltCount_;
      c.baseTiltMean = tiltSum_ / double(tiltCount_);
    }
    c.velocityExceeded += f.speedRatio > 1.0 + 1e-9;
    c.accelerationSpikes += f.accelerationSpike;
  }

  const Model& model_;
  QualitySetup setup_;
  Data data_;
  std::vector<FrameQuality> frames_;
  ClipQuality clip_;
  std::vector<char> down_;      // per sole corner: on the ground at the last frame
  std::vector<double> travel_;  // per corner: horizontal path since it touched down
  std::vector<Vector3> last_;   // per corner: where it was at the last frame
  std::vector<Eigen::Vector2d> scratch_;
  Eigen::VectorXd previousJoints_, previousVelocity_;
  double tiltSum_ = 0;
  long tiltCount_ = 0;
};

}  // namespace retarget
