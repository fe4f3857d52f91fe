#pragma once
// Which limb each body of a humanoid is on, from the kinematic tree and the zero posture alone:
// what `retarget info` prints and what a mapping is written from. Each leaf of the tree (a
// hand, a foot, the head, a finger) is classed by where it sits in the base frame at zero
// (z up): far below the base, a leg; near the middle line, the head (or the top of the trunk);
// else an arm. Left is z × forward, and forward is where the knees say (a knee, the leg joint
// halfway down the leg, flexes the shank backward: the foot moves against forward), +x when
// the robot has no knees to tell. A body whose subtree holds leaves of one class belongs to that
// limb; a body above leaves of several classes is the trunk.

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "retarget/kinematics/forward_kinematics.hpp"

namespace retarget {

enum class Limb { Trunk, Head, LeftArm, RightArm, LeftLeg, RightLeg };

inline const char* toString(Limb limb) {
  switch (limb) {
    case Limb::Trunk:
      return "trunk";
    case Limb::Head:
      return "head";
    case Limb::LeftArm:
      return "left arm";
    case Limb::RightArm:
      return "right arm";
    case Limb::LeftLeg:
      return "left leg";
    case Limb::RightLeg:
      return "right leg";
  }
  return "unknown";
}

/// The limb of every body (index as in the model), the robot's height at zero and its forward.
struct Limbs {
  std::vector<Limb> ofBody;
  double height = 0.0;                 // highest frame minus lowest at the zero posture, m
  Vector3 forward = Vector3::UnitX();  // in the base frame, horizontal
  bool forwardFromKnees = false;       // false: no knee to tell, +x assumed
};

/// A range that bends one way from zero (a knee, an elbow): finite, wider than 0.5 rad, and at
/// least three times as far on one side as on the other.
inline bool oneSidedRange(const JointLimits& l) {
  return std::isfinite(l.lower) && std::isfinite(l.upper) && l.upper - l.lower > 0.5 &&
         (std::abs(l.upper) >= 3 * std::abs(l.lower) || std::abs(l.lower) >= 3 * std::abs(l.upper));
}

inline Limbs findLimbs(const Model& model) {
  Data data(model);
  forwardKinematics(model, data, Pose::identity(), Eigen::VectorXd::Zero(model.variableCount()));
  updateFramePlacements(model, data);
  double top = -kInfinity, bottom = kInfinity;
  for (const Pose& f : data.oMf) {
    top = std::max(top, f.p.z());
    bottom = std::min(bottom, f.p.z());
  }
  Limbs out;
  out.height = top > bottom ? top - bottom : 0.0;
  const int n = model.bodyCount();
  std::vector<int> children(std::size_t(n), 0);
  for (int b = 1; b < n; ++b) ++children[std::size_t(model.body(b).parent)];
  // The class of each leaf, from its farthest frame from the base (a foot's sole, a finger tip).
  std::vector<Vector3> reach(std::size_t(n), Vector3::Zero());
  std::vector<double> far(std::size_t(n), -1.0);
  for (int f = 0; f < model.frameCount(); ++f) {
    const int b = model.frame(f).body;
    const double d = data.oMf[std::size_t(f)].p.norm();
    if (d > far[std::size_t(b)]) {
      far[std::size_t(b)] = d;
      reach[std::size_t(b)] = data.oMf[std::size_t(f)].p;
    }
  }
  const double H = std::max(out.height, 1e-6);
  const auto isLeg = [&](int b) { return reach[std::size_t(b)].z() < -0.25 * H; };
  // Forward from each leg's knee: the joint on the leg's path whose origin is nearest halfway
  // between the leg's top joint and its end, flexed 0.3 rad into its one-sided range.
  Vector3 forward = Vector3::Zero();
  for (int leaf = 1; leaf < n; ++leaf) {
    if (children[std::size_t(leaf)] != 0 || !isLeg(leaf)) continue;
    std::vector<int> path;
    for (int b = leaf; b > 0; b = model.body(b).parent) path.push_back(b);
    const double topZ = data.oMb[std::size_t(path.back())].p.z();
    const double endZ = reach[std::size_t(leaf)].z();
    int knee = -1;
    for (const int b : path) {
      const int v = model.body(b).variable;
      if (v < 0) continue;
      const bool oneSided = oneSidedRange(model.variable(v).limits);
      const double mid = 0.5 * (topZ + endZ);
      if (oneSided && (knee < 0 || std::abs(data.oMb[std::size_t(b)].p.z() - mid) <
                                       std::abs(data.oMb[std::size_t(knee)].p.z() - mid)))
        knee = b;
    }
    if (knee < 0) continue;
    const int v = model.body(knee).variable;
    const JointLimits& l = model.variable(v).limits;
    Eigen::VectorXd s = Eigen::VectorXd::Zero(model.variableCount());
    s[v] = std::abs(l.upper) > std::abs(l.lower) ? 0.3 : -0.3;
    Data bent(model);
    forwardKinematics(model, bent, Pose::identity(), s);
    // The leaf's farthest point, carried by the bent leaf body.
    const Vector3 local = data.oMb[std::size_t(leaf)].inverse().act(reach[std::size_t(leaf)]);
    Vector3 back = bent.oMb[std::size_t(leaf)].act(local) - reach[std::size_t(leaf)];
    back.z() = 0;
    if (back.norm() > 1e-4) forward -= back.normalized();
  }
  if (forward.norm() > 1e-9) {
    out.forward = forward.normalized();
    out.forwardFromKnees = true;
  }
  const Vector3 left = Vector3::UnitZ().cross(out.forward);
  const auto leafClass = [&](int b) {
    const Vector3& p = reach[std::size_t(b)];
    const double side = p.dot(left);
    if (isLeg(b)) return side >= 0 ? Limb::LeftLeg : Limb::RightLeg;
    if (std::abs(side) < 0.06 * H) return Limb::Head;
    return side > 0 ? Limb::LeftArm : Limb::RightArm;
  };
  // Bottom-up: a body's classes are its leaves'; one class is a limb, several the trunk.
  constexpr int kNone = -1, kMixed = -2;
  std::vector<int> cls(std::size_t(n), kNone);
  for (int b = n - 1; b >= 0; --b) {
    if (children[std::size_t(b)] == 0 && b > 0) cls[std::size_t(b)] = int(leafClass(b));
    if (b == 0) break;
    int& up = cls[std::size_t(model.body(b).parent)];
    const int mine = cls[std::size_t(b)];
    up = up == kNone ? mine : (up == mine ? up : kMixed);
  }
  out.ofBody.assign(std::size_t(n), Limb::Trunk);
  for (int b = 1; b < n; ++b)
    if (cls[std::size_t(b)] >= 0) out.ofBody[std::size_t(b)] = Limb(cls[std::size_t(b)]);
  return out;
}

}  // namespace retarget
