#pragma once
// The robot's calibration posture solved from the person's (docs/retargeting.md, "Calibration
// from the recording's skeleton"). Calibration pairs one human frame with one robot posture;
// a mapping file lists that posture (`calibration: joints:`), but a recording's rest pose need
// not be it: CMU MotionBuilder skeletons rest with the legs spread 20°, and A-poses hang the arms
// 30–45° down. So the listed joints are the robot in the pose's ideal form, and the solve moves
// them by what the person departs from it.
//
// Per limb, the direction of its root (upper arm: shoulder to elbow, upper leg: hip to knee) is
// taken from its link's origin to the next mapped link's. The ideal person's direction is the
// robot's listed one snapped to the nearest axis of the robot's base (down, sideways, forward).
// The rotation from that axis to the person's actual direction is applied to the robot's listed
// direction, and the shoulder and hip joints are solved so that every limb takes its rotated
// direction. A robot whose link origins are off its limbs' axes keeps that offset, since only
// rotations of its own directions are asked. Departures under 10° are the skeleton's own and
// are left alone; elbows, knees, the trunk and every joint that no limb determines keep their
// listed values.
// Set-up code: allocates, never called per tick.

#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "retarget/core/error.hpp"
#include "retarget/kinematics/forward_kinematics.hpp"
#include "retarget/lie/so3.hpp"
#include "retarget/retargeting/human_frame.hpp"
#include "retarget/retargeting/link_map.hpp"

namespace retarget {

struct PostureSolveOptions {
  /// rad: a limb whose person direction is within this angle of the ideal keeps its listed
  /// direction (a skeleton's own offsets, not a pose); beyond it the whole departure is taken.
  double fitTolerance = 10.0 * kPi / 180;
  /// rad: a limb whose listed direction is further than this from every base axis has no
  /// ideal direction (a clavicle, an origin off the limb's line) and is left out.
  double axisTolerance = 25.0 * kPi / 180;
  double regularization = 1e-4;  // pull of every joint towards its listed value
  int maxIterations = 100;
};

struct CalibrationPosture {
  Eigen::VectorXd listed;  // the initial guess (the mapping's joints)
  Eigen::VectorXd joints;  // the solved posture (the listed one when it already fit)
  int directions = 0;      // limb directions matched
  double worstBefore = 0;  // rad: the largest limb departure from its target, listed
  double worstAfter = 0;   // rad: the same at the solved joints
  bool solved = false;     // false: the listed joints were kept (they fit, or no limb)
};

namespace detail {

/// A chain of the map: link `to` hangs below link `from` on the robot (nearest mapped body
/// above it) and its segment below `from`'s on the person (nearest mapped segment above it).
struct LimbPair {
  int from, to;    // robot frames
  Vector3 target;  // unit direction asked of the robot, in its world
};

}  // namespace detail

/// `segmentParents`: the parent of each of map.segments (−1 for a root). `window`: the
/// calibration frames (positions averaged). `listed`: the mapping's posture. Links or segments that
/// are missing, frames without positions: no pair, no change.
inline CalibrationPosture solveCalibrationPosture(const Model& robot, const LinkMap& map,
                                                  const std::vector<int>& segmentParents,
                                                  const std::vector<const HumanFrame*>& window,
                                                  const Eigen::VectorXd& listed,
                                                  const PostureSolveOptions& options = {}) {
  const int n = robot.variableCount();
  CalibrationPosture out;
  out.joints = listed;
  if (listed.size() != n)
    throw Error("solveCalibrationPosture: " + std::to_string(listed.size()) +
                " joint values for robot '" + robot.name() + "' with " + std::to_string(n));
  out.listed = listed;
  const int segments = static_cast<int>(map.segments.size());
  if (window.empty() || static_cast<int>(segmentParents.size()) != segments) return out;
  // The person's segment origins, averaged over the window.
  std::vector<Vector3> x(static_cast<std::size_t>(segments), Vector3::Zero());
  for (const HumanFrame* f : window) {
    if (static_cast<int>(f->positions.size()) < segments) return out;
    for (int s = 0; s < segments; ++s) x[s] += f->positions[s] / double(window.size());
  }
  // Which mapped link (index into map.links) sits on each robot body and each segment.
  const int links = static_cast<int>(map.links.size());
  std::vector<int> frameOf(links, -1), linkOnBody(robot.bodyCount(), -1),
      linkOnSegment(segments, -1);
  for (int i = 0; i < links; ++i) {
    frameOf[i] = robot.findFrame(map.links[i].robotLink);
    const int seg = map.links[i].segment;
    if (frameOf[i] < 0 || seg < 0 || seg >= segments) continue;
    linkOnBody[robot.frame(frameOf[i]).body] = i;
    linkOnSegment[seg] = i;
  }
  // Pairs along chains: a link whose robot parent link and person parent link agree, and that
  // parent has no other mapped child (a branch, the pelvis or the chest, has no one direction).
  std::vector<int> parentLink(links, -1), children(links, 0);
  for (int j = 0; j < links; ++j) {
    if (frameOf[j] < 0) continue;
    int robotParent = -1;
    for (int b = robot.body(robot.frame(frameOf[j]).body).parent; b >= 0 && robotParent < 0;
         b = robot.body(b).parent)
      robotParent = linkOnBody[b];
    int personParent = -1;
    for (int s = segmentParents[map.links[j].segment]; s >= 0 && personParent < 0;
         s = segmentParents[s])
      personParent = linkOnSegment[s];
    if (robotParent >= 0 && robotParent == personParent) {
      parentLink[j] = robotParent;
      ++children[robotParent];
    }
  }
  Data data(robot);
  forwardKinematics(robot, data, Pose{}, out.joints);
  const auto origin = [&](int frame) { return updateFramePlacement(robot, data, frame).p; };
  // The limbs' roots by their segments' canonical names: the upper arm's direction (shoulder to
  // elbow) and the upper leg's (hip to knee). Elbows and knees keep their listed bend: the
  // forearm's and shank's directions in rest poses are the skeleton's own offsets as often as a
  // pose (DAZ rest poses bend the forearm 17° backwards, past what an elbow does), and the
  // spine, the head, clavicles and feet have no ideal direction.
  const auto limbPair = [&](int i, int j) {
    const std::string& a = map.segments[map.links[i].segment];
    const std::string& b = map.segments[map.links[j].segment];
    for (const char* side : {"Left", "Right"})
      for (const auto& [from, to] : {std::pair{"UpperArm", "ForeArm"}, {"UpperLeg", "LowerLeg"}})
        if (a == std::string(side) + from && b == std::string(side) + to) return true;
    return false;
  };
  // The joints a limb's root may move: those between its link and the link it hangs from (the
  // chest's for an arm, the pelvis's for a leg); the trunk keeps its listed posture.
  std::vector<char> movable(static_cast<std::size_t>(n), 0);
  const auto allowRoot = [&](int i) {
    const int stop = parentLink[i] >= 0 ? robot.frame(frameOf[parentLink[i]]).body : 0;
    for (int b = robot.frame(frameOf[i]).body; b > 0 && b != stop; b = robot.body(b).parent)
      if (robot.body(b).variable >= 0)
        movable[static_cast<std::size_t>(robot.body(b).variable)] = 1;
  };
  std::vector<detail::LimbPair> pairs;
  for (int j = 0; j < links; ++j) {
    const int i = parentLink[j];
    if (i < 0 || children[i] != 1 || !limbPair(i, j)) continue;
    const Vector3 person =
        map.robotWorld_R_humanWorld * (x[map.links[j].segment] - x[map.links[i].segment]);
    const Vector3 listedDir = origin(frameOf[j]) - origin(frameOf[i]);
    if (!(person.norm() > 1e-6) || !(listedDir.norm() > 1e-6)) continue;
    // The ideal person's direction: the listed one snapped to the nearest base axis.
    Eigen::Index axis = 0;
    const double along = listedDir.normalized().cwiseAbs().maxCoeff(&axis);
    if (along < std::cos(options.axisTolerance)) continue;
    Vector3 ideal = Vector3::Zero();
    ideal[axis] = listedDir[axis] > 0 ? 1.0 : -1.0;
    const Vector3 actual = person.normalized();
    const double departure = angleBetweenVectors(ideal, actual);
    const Quaternion turn = departure > options.fitTolerance
                                ? Quaternion::FromTwoVectors(ideal, actual)
                                : Quaternion::Identity();
    pairs.push_back({frameOf[i], frameOf[j], (turn * listedDir.normalized()).normalized()});
    allowRoot(i);
  }
  out.directions = static_cast<int>(pairs.size());
  if (pairs.empty()) return out;

  std::vector<Vector3> robotDir(pairs.size());
  const auto directionsAt = [&](const Eigen::VectorXd& s) {
    forwardKinematics(robot, data, Pose{}, s);
    for (std::size_t p = 0; p < pairs.size(); ++p) {
      const Vector3 d = updateFramePlacement(robot, data, pairs[p].to).p -
                        updateFramePlacement(robot, data, pairs[p].from).p;
      robotDir[p] = d / std::max(d.norm(), 1e-12);
    }
  };
  const auto worstAngle = [&] {
    double worst = 0;
    for (std::size_t p = 0; p < pairs.size(); ++p)
      worst = std::max(worst, angleBetweenVectors(robotDir[p], pairs[p].target));
    return worst;
  };
  const int rows = 3 * static_cast<int>(pairs.size()) + n;
  const double reg = std::sqrt(options.regularization);
  const auto residual = [&](const Eigen::VectorXd& s, Eigen::VectorXd& r) {
    directionsAt(s);
    r.resize(rows);
    int row = 0;
    for (std::size_t p = 0; p < pairs.size(); ++p, row += 3)
      r.segment<3>(row) = robotDir[p] - pairs[p].target;
    r.tail(n) = reg * (s - out.listed);
  };
  directionsAt(out.joints);
  out.worstBefore = out.worstAfter = worstAngle();
  if (out.worstBefore <= 1e-6) return out;  // every limb as listed

  // Levenberg–Marquardt over the joints, projected onto their limits; the Jacobian by forward
  // differences (a few hundred forward kinematics: set-up work).
  // Within the limits, widened to the listed value where that is outside them (a calibration
  // posture is geometry, not a command: iCub's is listed with its elbows at 0, below their 15°).
  const auto clampToLimits = [&](Eigen::VectorXd& s) {
    for (int v = 0; v < n; ++v) {
      const JointLimits& l = robot.variable(v).limits;
      s[v] = std::clamp(s[v], std::min(l.lower, listed[v]), std::max(l.upper, listed[v]));
    }
  };
  Eigen::VectorXd s = out.joints, r, rTrial, trial;
  Eigen::MatrixXd J(rows, n);
  residual(s, r);
  double cost = r.squaredNorm(), mu = 1e-3;
  for (int it = 0; it < options.maxIterations; ++it) {
    constexpr double h = 1e-7;
    for (int v = 0; v < n; ++v) {
      if (!movable[static_cast<std::size_t>(v)]) {  // held at its listed value
        J.col(v).setZero();
        J(rows - n + v, v) = reg;
        continue;
      }
      trial = s;
      trial[v] += h;
      residual(trial, rTrial);
      J.col(v) = (rTrial - r) / h;
    }
    const Eigen::MatrixXd A = J.transpose() * J;
    const Eigen::VectorXd g = J.transpose() * r;
    bool accepted = false;
    while (!accepted && mu < 1e10) {
      Eigen::MatrixXd damped = A;
      damped.diagonal() += mu * (A.diagonal().array() + 1e-9).matrix();
      trial = s - damped.ldlt().solve(g);
      clampToLimits(trial);
      residual(trial, rTrial);
      if (rTrial.squaredNorm() < cost) {
        accepted = true;
        mu = std::max(mu / 3, 1e-12);
      } else {
        mu *= 4;
      }
    }
    if (!accepted) break;
    const double moved = (trial - s).lpNorm<Eigen::Infinity>();
    const double previous = cost;
    s = trial;
    r = rTrial;
    cost = r.squaredNorm();
    if (moved < 1e-10 || previous - cost < 1e-14 * (1 + previous)) break;
  }
  directionsAt(s);
  out.worstAfter = worstAngle();
  out.joints = s;
  out.solved = true;
  return out;
}

}  // namespace retarget
