#pragma once
// Recovery from discontinuities in a recording (OfflineOptions::recoverJumps). A frame whose
// segments turn further than any person turns in a frame interval (05_14_daz turns the hips
// 178° between its first two frames) leaves the streamed robot in the basin it was in: bound by
// its velocity limits, each step only approaches the new targets, and the nearest optimum is
// often a wrong one (tilted, lying, the arms the long way round). On such a frame the offline
// loop also solves the frame afresh, from the neutral posture with the heading re-aligned, and
// keeps whichever of the two has the lower error potential.

#include <Eigen/Core>
#include <algorithm>
#include <array>

#include "retarget/constraints/center_of_mass_support.hpp"
#include "retarget/constraints/foot_contact.hpp"
#include "retarget/constraints/support_polygon.hpp"
#include "retarget/kinematics/center_of_mass.hpp"
#include "retarget/kinematics/forward_kinematics.hpp"
#include "retarget/lie/so3.hpp"
#include "retarget/model/data.hpp"
#include "retarget/retargeting/human_frame.hpp"
#include "retarget/retargeting/link_map.hpp"
#include "retarget/retargeting/stream_recovery.hpp"

namespace retarget {

/// The largest rotation (rad) of a mapped segment from frame `a` to frame `b`.
inline double largestSegmentTurn(const LinkMap& map, const HumanFrame& a, const HumanFrame& b) {
  double largest = 0;
  for (const MappedLink& link : map.links) {
    const int s = link.segment;
    if (s < 0 || s >= a.segmentCount() || s >= b.segmentCount()) continue;
    largest = std::max(largest, a.orientations[s].angularDistance(b.orientations[s]));
  }
  return largest;
}

/// The rotation (rad) of segment `segment` from frame `a` to frame `b` (0 for −1 or a segment
/// a frame lacks).
inline double segmentTurn(int segment, const HumanFrame& a, const HumanFrame& b) {
  if (segment < 0 || segment >= a.segmentCount() || segment >= b.segmentCount()) return 0.0;
  return a.orientations[segment].angularDistance(b.orientations[segment]);
}

/// Frees the feet of an offline retargeter from FootContact and CenterOfMassSupport, for a
/// frame solved from scratch (initialisation, a jump): anchored where an old posture had them,
/// they would hold the new one there.
template <class R>
void releaseFeet(R& rt) {
  FootContact& contact = rt.template constraint<FootContact>();
  CenterOfMassSupport& support = rt.template constraint<CenterOfMassSupport>();
  for (int f = 0; f < contact.footCount(); ++f) contact.release(f);
  for (int f = 0; f < support.footCount(); ++f) {
    support.setStance(f, false);
    support.setContact(f, false);
  }
}

/// Anchors each stance foot of FootContact anew, where it is at the next step.
template <class R>
void reanchorFeet(R& rt) {
  FootContact& contact = rt.template constraint<FootContact>();
  for (int f = 0; f < contact.footCount(); ++f)
    if (contact.stance(f)) {  // swing, then stance: anchored at the next step
      contact.setStance(f, false);
      contact.setStance(f, true);
    }
}

/// Whether the CoM of `rt`'s posture is over the support CenterOfMassSupport held on the last
/// step, by its margin (less 1 mm for the step's linearisation); true where that has no hull
/// (no feet, or none down). `data` is a workspace.
template <class R>
bool weightOverSupport(const R& rt, Data& data) {
  const CenterOfMassSupport& support = rt.template constraint<CenterOfMassSupport>();
  if (support.hullSize() < 3) return true;
  forwardKinematics(rt.model(), data, rt.basePose(), rt.jointPositions());
  const Eigen::Vector2d com = centerOfMass(rt.model(), data).template head<2>();
  std::array<Eigen::Vector2d, 4 * CenterOfMassSupport::kMaxFeet + 1> hull;
  for (int i = 0; i < support.hullSize(); ++i) hull[std::size_t(i)] = support.hullVertex(i);
  return hullClearance(hull.data(), support.hullSize(), com) >= support.margin() - 1e-3;
}

/// Steps `rt` on `frame`'s targets held still (no angular velocity) until every foot in
/// contact is down, level and on the ground (FootContact::grounded), and the CoM over the
/// support (weightOverSupport), at most `maxSteps` steps of `dt`: a posture solved afresh stands
/// where its feet were put, a tilted foot is put down level and the weight moved over the feet
/// in the steps a robot would take to do it. Returns the steps taken.
template <class R>
int putFeetDown(R& rt, const HumanFrame& frame, double dt, int maxSteps = 200) {
  const FootContact& contact = rt.template constraint<FootContact>();
  Data data(rt.model());
  HumanFrame still = frame;
  for (Vector3& w : still.angularVelocities) w.setZero();
  rt.setTargets(still);
  int steps = 0;
  for (; steps < maxSteps; ++steps) {
    bool any = false, down = steps > 0;
    for (int f = 0; f < contact.footCount(); ++f)
      if (contact.stance(f)) {
        any = true;
        down = down && contact.grounded(f);
      }
    if (!any || (down && weightOverSupport(rt, data))) break;
    rt.step(dt);
  }
  rt.setTargets(frame);
  return steps;
}

/// After `rt` was stepped onto `frame`: solves the frame afresh on a copy of it
/// (Retargeter::restart, with `release(copy)` run first: free the feet, so that contacts
/// anchored in the old basin do not hold the new one) and takes that posture when it puts the
/// error potential, measured on `rt` itself, below `gain` times the stepped one's; otherwise
/// keeps the stepped posture. Returns whether the fresh posture was taken. (On a copy, since a
/// fixed base's restart also re-aims the heading it holds the person to; the posture is judged
/// under `rt`'s own.)
template <class R, class Release>
bool recoverFromJump(R& rt, const HumanFrame& frame, double gain, Release&& release) {
  const double stepped = errorPotential(rt);
  R fresh(rt);
  release(fresh);
  fresh.restart(frame);
  const Pose base = rt.basePose();
  const Eigen::VectorXd joints = rt.jointPositions();
  rt.setConfiguration(fresh.basePose(), fresh.jointPositions());
  if (errorPotential(rt) < gain * stepped) return true;
  rt.setConfiguration(base, joints);
  return false;
}

}  // namespace retarget
