#pragma once
// Which robot body stands for which human segment, from the kinematic tree and the zero
// posture alone (what `retarget init-map` writes a mapping from; docs/new_robot.md).
//
// findLimbs (kinematics/limbs.hpp) says which limb each body is on. Per limb, the main path
// runs from the limb's first body to its farthest end (the hand's or the sole's far point).
// On it:
// - the hinge (elbow, knee) is the flexion joint nearest halfway along the path: its axis
//   across the distal segment, one-sided ranges preferred (a knee bends one way);
// - the upper segment (UpperArm, UpperLeg) is the body the hinge hangs from, above the joints
//   that share the hinge's origin (a ball joint's other axes), unless the only twist of the
//   upper segment is among those (NAO's elbow yaw): below every joint that turns it, so that it
//   takes the whole upper segment's orientation;
// - the lower segment (ForeArm, LowerLeg) is the hinge's body, or, on an arm, the last body
//   above the wrist's joints when there are joints between the elbow and the wrist (a forearm
//   twist: its pronation is then the robot's too);
// - the hand is the first body below the elbow with several child bodies (a palm with
//   fingers) or the end of the path; the foot is the last body of the ankle's joints (those within
//   a tenth of the leg's length of the first joint below the knee), so toes stay off it.
// The pelvis is the body the legs hang from, the chest (T8) the one the arms hang from, the
// head the end of the head's chain or its first branch (the eyes).
// Set-up code: allocates, never called per tick.

#include <algorithm>
#include <array>
#include <cmath>
#include <string>
#include <vector>

#include "retarget/kinematics/limbs.hpp"

namespace retarget {

/// One arm or leg: bodies on its main path (top first) and the bodies chosen for its three
/// segments. −1 where the limb has none (an arm without a wrist joint has no separate hand).
struct LimbChain {
  Limb limb = Limb::Trunk;
  std::vector<int> path;         // bodies, from the limb's first body down to its end
  int upper = -1;                // UpperArm / UpperLeg
  int lower = -1;                // ForeArm / LowerLeg
  int end = -1;                  // Hand / Foot
  int hinge = -1;                // the elbow's or knee's body (its joint flexes the limb)
  bool lowerAfterHinge = false;  // the forearm lies below the elbow's body (joints between)
  int upperTwist = -1;         // a twist at the hinge that is the upper segment's (NAO's elbow yaw)
  bool hingeOneSided = false;  // the hinge's range lies (mostly) on one side of zero
  double length = 0.0;         // m: along the path, from its first joint to the far end
  Vector3 farPoint = Vector3::Zero();  // the end's farthest frame, base frame at zero
  bool found() const { return upper >= 0 && lower >= 0; }
};

struct RobotLayout {
  Limbs limbs;
  int pelvis = -1;  // the body the legs hang from; −1: no legs
  int chest = -1;   // the body the arms hang from; −1: no arms
  int head = -1;    // −1: no head that a joint moves
  LimbChain leftArm, rightArm, leftLeg, rightLeg;
  std::array<const LimbChain*, 4> chains() const {
    return {&leftArm, &rightArm, &leftLeg, &rightLeg};
  }
};

namespace detail {

inline std::vector<std::vector<int>> childBodies(const Model& model) {
  std::vector<std::vector<int>> children(std::size_t(model.bodyCount()));
  for (int b = 1; b < model.bodyCount(); ++b)
    children[std::size_t(model.body(b).parent)].push_back(b);
  return children;
}

/// A body whose own independent revolute joint moves it (not a mimic's follower, not fixed).
inline bool drivesOwnJoint(const Model& model, int body) {
  const int v = model.body(body).variable;
  return v >= 0 && model.variable(v).body == body && model.body(body).type != JointType::Prismatic;
}

inline LimbChain findChain(const Model& model, const Data& zero, const Limbs& limbs,
                           const std::vector<std::vector<int>>& children, Limb limb) {
  LimbChain chain;
  chain.limb = limb;
  const auto on = [&](int b) { return limbs.ofBody[std::size_t(b)] == limb; };
  int top = -1;
  for (int b = 1; b < model.bodyCount() && top < 0; ++b)
    if (on(b) && !on(model.body(b).parent)) top = b;
  if (top < 0) return chain;
  const Vector3 start = zero.oMb[std::size_t(top)].p;
  // The end: the frame of the limb farthest from its first joint (the sole's far corner sits on
  // the foot, a finger tip on the hand).
  // Of frames as far within a millimetre, the deepest body's: an ankle's last joint often sits
  // where the one before it does.
  double farthest = -1;
  for (int f = 0; f < model.frameCount(); ++f)
    if (on(model.frame(f).body))
      farthest = std::max(farthest, (zero.oMf[std::size_t(f)].p - start).norm());
  int endFrame = -1;
  for (int f = 0; f < model.frameCount(); ++f)
    if (on(model.frame(f).body) && (zero.oMf[std::size_t(f)].p - start).norm() > farthest - 1e-3 &&
        (endFrame < 0 || model.frame(f).body > model.frame(endFrame).body))
      endFrame = f;
  chain.farPoint = zero.oMf[std::size_t(endFrame)].p;
  for (int b = model.frame(endFrame).body; b != model.body(top).parent; b = model.body(b).parent)
    chain.path.insert(chain.path.begin(), b);
  // Arc length of each body's joint origin along the path.
  std::vector<double> arc(chain.path.size(), 0.0);
  for (std::size_t k = 1; k < chain.path.size(); ++k)
    arc[k] = arc[k - 1] +
             (zero.oMb[std::size_t(chain.path[k])].p - zero.oMb[std::size_t(chain.path[k - 1])].p)
                 .norm();
  chain.length = arc.back() + (chain.farPoint - zero.oMb[std::size_t(chain.path.back())].p).norm();
  if (chain.length < 1e-6) return chain;
  // The hinge: a flexion joint (axis across the segment it carries) nearest halfway.
  int best = -1;
  double bestScore = kInfinity;
  for (std::size_t k = 1; k < chain.path.size(); ++k) {
    const int b = chain.path[k];
    if (!drivesOwnJoint(model, b)) continue;
    const double fraction = arc[k] / chain.length;
    if (fraction < 0.2 || fraction > 0.8) continue;
    const Vector3 distal = chain.farPoint - zero.oMb[std::size_t(b)].p;
    if (distal.norm() < 1e-6 || std::abs(zero.axis[std::size_t(b)].dot(distal.normalized())) > 0.5)
      continue;
    const bool oneSided = oneSidedRange(model.variable(model.body(b).variable).limits);
    // Ties (a ball joint's three axes at one point) go to the axis a person's hinge has: across
    // the limb and the forward direction, so that it folds the limb forward or backward.
    const Vector3 across = distal.cross(limbs.forward);
    const double plane =
        across.norm() > 1e-9 ? std::abs(zero.axis[std::size_t(b)].dot(across.normalized())) : 0.0;
    const double score = std::abs(fraction - 0.5) + (oneSided ? 0.0 : 1.0) + 0.01 * (1 - plane);
    if (score < bestScore) {
      bestScore = score;
      best = int(k);
    }
  }
  if (best < 1) return chain;
  chain.hinge = chain.path[std::size_t(best)];
  chain.hingeOneSided = bestScore < 0.9;
  // A hinge's joint may share its origin with others (a human model's elbow as two joints with
  // dummy bodies between): the upper segment is the deepest body above that cluster, the lower
  // the last body of it.
  const Vector3 hingeAt = zero.oMb[std::size_t(chain.hinge)].p;
  const auto atHinge = [&](int b) {
    return (zero.oMb[std::size_t(b)].p - hingeAt).norm() <= 0.02 * chain.length;
  };
  std::size_t upperAt = std::size_t(best) - 1;
  while (upperAt > 0 && atHinge(chain.path[upperAt])) --upperAt;
  // Unless nothing above the cluster twists the upper segment: then a twist in the cluster is
  // the upper segment's own (NAO's elbow yaw, at the elbow, turns the upper arm: its shoulder
  // has pitch and roll only), and the upper segment is the body it moves.
  {
    const Vector3 along = (hingeAt - zero.oMb[std::size_t(chain.path.front())].p).normalized();
    const auto twists = [&](std::size_t k) {
      const int b = chain.path[k];
      return drivesOwnJoint(model, b) &&
             std::abs(zero.axis[std::size_t(b)].dot(along)) > std::cos(25.0 * kPi / 180);
    };
    bool twisted = false;
    for (std::size_t k = 0; k <= upperAt; ++k) twisted = twisted || twists(k);
    for (std::size_t k = upperAt + 1; !twisted && k < std::size_t(best); ++k)
      if (twists(k)) {
        chain.upperTwist = chain.path[k];
        upperAt = k;
      }
  }
  chain.upper = chain.path[upperAt];
  std::size_t lowerAt = std::size_t(best);
  while (lowerAt + 1 < chain.path.size() && atHinge(chain.path[lowerAt + 1])) ++lowerAt;
  chain.lower = chain.path[lowerAt];
  best = int(lowerAt);  // what follows starts below the cluster
  const bool leg = limb == Limb::LeftLeg || limb == Limb::RightLeg;
  const auto indexOf = [&](int b) {
    return std::size_t(std::find(chain.path.begin(), chain.path.end(), b) - chain.path.begin());
  };
  if (leg) {
    // The foot: the last body of the ankle's joints.
    const std::size_t first = std::size_t(best) + 1;
    chain.end = chain.path.back();
    if (first < chain.path.size()) {
      const Vector3 ankle = zero.oMb[std::size_t(chain.path[first])].p;
      chain.end = chain.path[first];
      for (std::size_t k = first; k < chain.path.size(); ++k)
        if ((zero.oMb[std::size_t(chain.path[k])].p - ankle).norm() <= 0.1 * chain.length)
          chain.end = chain.path[k];
        else
          break;
    } else {
      chain.end = -1;  // the knee's body is the last: no foot that moves on its own
    }
    return chain;
  }
  // The hand: the first body below the hinge with several child bodies, or the path's end.
  chain.end = -1;
  for (std::size_t k = std::size_t(best) + 1; k < chain.path.size(); ++k) {
    const int b = chain.path[k];
    if (children[std::size_t(b)].size() >= 2 || k + 1 == chain.path.size()) {
      chain.end = b;
      break;
    }
  }
  // The forearm runs from the elbow to the wrist, the wrist being the joints at the hand's root
  // (those within 6 % of the arm's length of the hand's joint: iCub's pitch and yaw, DH-offset
  // by 2 cm; Baxter's w2, 12 cm beyond w1, is a hand roll of its own). The forearm segment is
  // the body above them when the elbow's cluster ends before it: it then takes the forearm's
  // twist too (iCub's wrist_prosup, Baxter's w0 and w1).
  if (chain.end >= 0) {
    const Vector3 wrist = zero.oMb[std::size_t(chain.end)].p;
    std::size_t first = indexOf(chain.end);
    while (first > std::size_t(best) + 1 &&
           (zero.oMb[std::size_t(chain.path[first - 1])].p - wrist).norm() <= 0.06 * chain.length)
      --first;
    if (first > std::size_t(best) + 1) {
      chain.lower = chain.path[first - 1];
      chain.lowerAfterHinge = true;
    }
  }
  return chain;
}

/// The deepest body that is an ancestor of (or equal to) both a and b.
inline int commonAncestor(const Model& model, int a, int b) {
  std::vector<int> up;
  for (int x = a; x >= 0; x = model.body(x).parent) up.push_back(x);
  for (int x = b; x >= 0; x = model.body(x).parent)
    if (std::find(up.begin(), up.end(), x) != up.end()) return x;
  return 0;
}

}  // namespace detail

inline RobotLayout findRobotLayout(const Model& model) {
  RobotLayout layout;
  layout.limbs = findLimbs(model);
  Data zero(model);
  forwardKinematics(model, zero, Pose::identity(), Eigen::VectorXd::Zero(model.variableCount()));
  updateFramePlacements(model, zero);
  const auto children = detail::childBodies(model);
  layout.leftArm = detail::findChain(model, zero, layout.limbs, children, Limb::LeftArm);
  layout.rightArm = detail::findChain(model, zero, layout.limbs, children, Limb::RightArm);
  layout.leftLeg = detail::findChain(model, zero, layout.limbs, children, Limb::LeftLeg);
  layout.rightLeg = detail::findChain(model, zero, layout.limbs, children, Limb::RightLeg);
  const auto hangFrom = [&](const LimbChain& a, const LimbChain& b) {
    if (a.path.empty() && b.path.empty()) return -1;
    if (a.path.empty() || b.path.empty())
      return model.body((a.path.empty() ? b : a).path.front()).parent;
    return detail::commonAncestor(model, model.body(a.path.front()).parent,
                                  model.body(b.path.front()).parent);
  };
  layout.pelvis = hangFrom(layout.leftLeg, layout.rightLeg);
  layout.chest = hangFrom(layout.leftArm, layout.rightArm);
  // The head: down the head's chain while it does not branch.
  for (int b = 1; b < model.bodyCount(); ++b) {
    if (layout.limbs.ofBody[std::size_t(b)] != Limb::Head ||
        layout.limbs.ofBody[std::size_t(model.body(b).parent)] == Limb::Head)
      continue;
    int h = b;
    while (children[std::size_t(h)].size() == 1) h = children[std::size_t(h)].front();
    if (layout.head < 0 ||
        zero.oMb[std::size_t(h)].p.z() > zero.oMb[std::size_t(layout.head)].p.z())
      layout.head = h;
  }
  return layout;
}

}  // namespace retarget
