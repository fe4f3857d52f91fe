#pragma once
// The robot's joint values in the two calibration poses a mapping lists (docs/new_robot.md):
// the N-pose (MVN's npose: standing, arms straight down along the body, palms in) and the
// T-pose (arms straight out sideways, palms down; MVN's tpose and identity, most BVH rest
// poses). A person's elbows and knees flex in a known plane in both: an elbow folds the hand
// forward, a knee the foot backward. So per limb, with the base level and upright:
//   - the upper segment (shoulder or hip point to the hinge) points down, or sideways for the
//     T-pose's arms;
//   - the lower segment (hinge to wrist or ankle) points the same way: the limb is straight;
//   - flexing the hinge moves the limb's end forward (arms) or backward (legs), which fixes the
//     twist of the upper segment (NAO's elbow yaw, Baxter's e0, Atlas's ely);
//   - a foot level at zero stays level.
// Solved together over every limb joint by damped Gauss-Newton from the zero posture and a few
// deterministic restarts, with a small pull towards zero and a penalty beyond the joint limits
// (a T-pose may lie beyond an arm's range: it is only the calibration's posture). The hinge's
// flexing side is the larger part of its range from where the limb is straight.
// Set-up code: allocates, never called per tick.

#include <Eigen/Cholesky>
#include <algorithm>
#include <cmath>
#include <random>
#include <string>
#include <vector>

#include "retarget/init_map/robot_layout.hpp"

namespace retarget {

enum class IdealPose { NPose, TPose };

inline const char* toString(IdealPose pose) {
  return pose == IdealPose::NPose ? "npose" : "tpose";
}

struct IdealPoseSolution {
  IdealPose pose = IdealPose::NPose;
  Eigen::VectorXd joints;  // every independent joint; 0 where no limb asks
  /// rad, over the solved limbs: the worst angle of a segment from its direction, and of a
  /// hinge's flexing direction from forward (or backward); a few degrees when the robot cannot
  /// take the pose exactly (an arm whose range stops short of a T-pose, an offset shoulder).
  double worstDirection = 0, worstFlexion = 0;
  int limbs = 0;  // limbs in the solve
};

namespace detail {

/// A limb's two segments as axes fixed in their bodies: the upper segment's in the body the
/// hinge hangs from, the lower one's in the hinge's body. Each is the zero posture's direction
/// between joint origins (shoulder or hip point to hinge, hinge to wrist or ankle), snapped to
/// the nearest axis of the base when within 25° of it: an elbow set off the arm's line by a
/// few centimetres (iCub) is the robot's build, not a pose, and asking the line between origins
/// to point straight down would turn the shoulder to make up for it.
struct LimbAxes {
  int upper = -1, hinge = -1, foot = -1;
  Vector3 upperAxis = Vector3::UnitZ(), lowerAxis = Vector3::UnitZ();  // in their bodies
  double flexSign = 1.0;
  bool oneSided = true;               // the hinge's range says which way it flexes
  int footAxis = -1;                  // −1: no foot to keep level
  Vector3 footUp = Vector3::UnitZ();  // in the foot body: the axis vertical at zero
  bool arm = true;
  double side = 1.0;          // +1 left, −1 right
  std::vector<int> clavicle;  // bodies above the shoulder or hip point (a clavicle's joints)
};

inline Vector3 unitOr(const Vector3& v, const Vector3& fallback) {
  const double n = v.norm();
  return n > 1e-9 ? Vector3(v / n) : fallback;
}

inline Vector3 snapToBaseAxis(const Vector3& direction) {
  Vector3 best = direction;
  double bestCos = std::cos(25.0 * kPi / 180);
  for (int k = 0; k < 3; ++k)
    for (const double sign : {1.0, -1.0}) {
      const Vector3 axis = sign * Vector3::Unit(k);
      if (axis.dot(direction) > bestCos) {
        bestCos = axis.dot(direction);
        best = axis;
      }
    }
  return best;
}

inline LimbAxes limbAxes(const Model& model, const Data& zero, const LimbChain& chain) {
  LimbAxes axes;
  axes.upper = chain.upper;
  axes.hinge = chain.hinge;
  axes.oneSided = chain.hingeOneSided;
  axes.arm = chain.limb == Limb::LeftArm || chain.limb == Limb::RightArm;
  axes.side = chain.limb == Limb::LeftArm || chain.limb == Limb::LeftLeg ? 1.0 : -1.0;
  const auto hingeAt = std::find(chain.path.begin(), chain.path.end(), chain.hinge);
  const Vector3 e = zero.oMb[std::size_t(chain.hinge)].p;
  const double reach = (e - zero.oMb[std::size_t(chain.path.front())].p).norm();
  // The shoulder or hip point: the deepest joint origin above the hinge that is at least half
  // the way up from it (the shoulder's joints, not the clavicle's).
  Vector3 p = zero.oMb[std::size_t(chain.path.front())].p;
  for (auto it = chain.path.begin(); it != hingeAt; ++it)
    if ((zero.oMb[std::size_t(*it)].p - e).norm() >= 0.5 * reach) p = zero.oMb[std::size_t(*it)].p;
  for (auto it = chain.path.begin(); it != hingeAt; ++it)
    if ((zero.oMb[std::size_t(*it)].p - p).norm() > 1e-3 &&
        (zero.oMb[std::size_t(*it)].p - e).norm() > (p - e).norm())
      axes.clavicle.push_back(*it);
  const Vector3 w = chain.end >= 0 && chain.end != chain.hinge ? zero.oMb[std::size_t(chain.end)].p
                                                               : chain.farPoint;
  axes.upperAxis = zero.oMb[std::size_t(chain.upper)].R.transpose() *
                   snapToBaseAxis(unitOr(e - p, -Vector3::UnitZ()));
  axes.lowerAxis = zero.oMb[std::size_t(chain.hinge)].R.transpose() *
                   snapToBaseAxis(unitOr(w - e, -Vector3::UnitZ()));
  if (!axes.arm && chain.end >= 0) {
    // The foot's up: a frame's z below the ankle that is level at zero (a sole frame, a corner
    // site), else the foot body's own axis nearest vertical; the foot is kept as level as it
    // stands at zero (Apollo's foot link is tilted 18° at zero while its sole is level).
    axes.foot = chain.end;
    const Pose& foot = zero.oMb[std::size_t(chain.end)];
    for (const Frame& f : model.frames()) {
      if (f.body != chain.end || axes.footAxis >= 0) continue;
      const Vector3 z = foot.R * f.body_M_frame.R.col(2);
      if (foot.act(f.body_M_frame.p).z() < foot.p.z() - 0.01 &&
          z.z() > std::cos(20.0 * kPi / 180)) {
        axes.footUp = f.body_M_frame.R.col(2);
        axes.footAxis = 3;
      }
    }
    for (int k = 0; k < 3 && axes.footAxis < 0; ++k)
      if (std::abs(foot.R(2, k)) > std::cos(20.0 * kPi / 180)) {
        axes.footUp = (foot.R(2, k) > 0 ? 1.0 : -1.0) * Vector3::Unit(k);
        axes.footAxis = k;
      }
  }
  return axes;
}

}  // namespace detail

inline IdealPoseSolution solveIdealPose(const Model& model, const RobotLayout& layout,
                                        IdealPose pose) {
  const int n = model.variableCount();
  IdealPoseSolution out;
  out.pose = pose;
  out.joints = Eigen::VectorXd::Zero(n);
  Data zero(model);
  forwardKinematics(model, zero, Pose::identity(), out.joints);
  const Vector3 forward = layout.limbs.forward;
  const Vector3 left = Vector3::UnitZ().cross(forward);
  std::vector<detail::LimbAxes> limbs;
  std::vector<std::vector<int>> limbVars;
  for (const LimbChain* chain : layout.chains()) {
    if (!chain->found()) continue;
    limbs.push_back(detail::limbAxes(model, zero, *chain));
    limbVars.emplace_back();
    for (int b = 1; b < model.bodyCount(); ++b)
      if (layout.limbs.ofBody[std::size_t(b)] == chain->limb && detail::drivesOwnJoint(model, b))
        limbVars.back().push_back(model.body(b).variable);
  }
  out.limbs = int(limbs.size());
  if (limbs.empty()) return out;
  Data data(model);
  const auto place = [&](const Eigen::VectorXd& q) {
    forwardKinematics(model, data, Pose::identity(), q);
  };
  const auto upperDir = [&](const detail::LimbAxes& l) -> Vector3 {
    return data.oMb[std::size_t(l.upper)].R * l.upperAxis;
  };
  const auto lowerDir = [&](const detail::LimbAxes& l) -> Vector3 {
    return data.oMb[std::size_t(l.hinge)].R * l.lowerAxis;
  };
  // Each hinge's straight value (the others at zero), and its flexing side from there.
  for (detail::LimbAxes& l : limbs) {
    const int v = model.body(l.hinge).variable;
    const JointLimits& lim = model.variable(v).limits;
    Eigen::VectorXd q = Eigen::VectorXd::Zero(n);
    double straight = 0, bestAlign = -kInfinity;
    for (int k = -720; k <= 720; ++k) {
      q[v] = k * kPi / 720;
      place(q);
      const double align = upperDir(l).dot(lowerDir(l));
      if (align > bestAlign + 1e-12) {
        bestAlign = align;
        straight = q[v];
      }
    }
    const double lower = std::isfinite(lim.lower) ? lim.lower : -kPi;
    const double upper = std::isfinite(lim.upper) ? lim.upper : kPi;
    if (!l.oneSided) {
      // A range that does not tell the flexing side (placeholder limits): the side that folds
      // the limb the person's way at zero.
      place(Eigen::VectorXd::Zero(n));
      const Vector3 wanted = l.arm ? forward : Vector3(-forward);
      l.flexSign = data.axis[std::size_t(l.hinge)].cross(lowerDir(l)).dot(wanted) >= 0 ? 1.0 : -1.0;
      continue;
    }
    l.flexSign = straight < lower                       ? 1.0
                 : straight > upper                     ? -1.0
                 : upper - straight >= straight - lower ? 1.0
                                                        : -1.0;
  }
  const auto direction = [&](const detail::LimbAxes& l) -> Vector3 {
    return l.arm && pose == IdealPose::TPose ? Vector3(l.side * left) : Vector3(-Vector3::UnitZ());
  };
  const auto flexing = [&](const detail::LimbAxes& l) {
    return Vector3(l.flexSign * data.axis[std::size_t(l.hinge)].cross(lowerDir(l)));
  };
  // One limb at a time, so that each finds its own best basin (a limb's restarts do not trade
  // against another's). A joint two limbs share (a mimic's leader) is solved with the first.
  // Within the joint limits where the pose allows (weight 1 per radian past a limit): the
  // retargeting starts from this posture, and a joint held past its limit there is a link that
  // cannot follow its segment.
  // The flexing plane sets the upper segment's twist, a weaker cue than where the segments
  // point (weighed at 1.0, iCub's T-pose traded 6° of arm direction for it and ended 1.0° worse
  // on 02_01 than its hand-written mapping; at 0.2, within 1° on all nine shared clips).
  constexpr double kPull = 0.01, kLimitWeight = 1.0, kFootWeight = 0.5, kFlexWeight = 0.2;
  std::mt19937 random(20261222);  // seeded: the same robot always gives the same file
  for (std::size_t li = 0; li < limbs.size(); ++li) {
    const detail::LimbAxes& l = limbs[li];
    const std::vector<int>& vars = limbVars[li];
    const int m = int(vars.size());
    const int rows = 12 + 2 * m;
    const auto residual = [&](const Eigen::VectorXd& q, Eigen::VectorXd& r) {
      place(q);
      r.setZero(rows);
      const Vector3 along = direction(l);
      r.segment<3>(0) = upperDir(l) - along;
      r.segment<3>(3) = lowerDir(l) - along;
      const Vector3 wanted = l.arm ? forward : Vector3(-forward);
      r.segment<3>(6) = kFlexWeight * (detail::unitOr(flexing(l), wanted) - wanted);
      if (l.footAxis >= 0) {
        const Vector3 up = data.oMb[std::size_t(l.foot)].R * l.footUp;
        r.segment<3>(9) = kFootWeight * (up - Vector3::UnitZ());
      }
      int k = 12;
      for (const int v : vars) {
        const JointLimits& lim = model.variable(v).limits;
        // A clavicle's joints are pulled harder: a person lifts the arms at the shoulder.
        const bool clavicle = std::find(l.clavicle.begin(), l.clavicle.end(),
                                        model.variable(v).body) != l.clavicle.end();
        r[k++] = (clavicle ? 30 * kPull : kPull) * q[v];
        r[k++] = kLimitWeight * std::max({0.0, q[v] - lim.upper, lim.lower - q[v]});
      }
    };
    Eigen::VectorXd r(rows), rPlus(rows);
    Eigen::MatrixXd jac(rows, m);
    const auto solveFrom = [&](Eigen::VectorXd q) {
      double lambda = 1e-3;
      residual(q, r);
      double cost = r.squaredNorm();
      for (int iteration = 0; iteration < 60; ++iteration) {
        for (int j = 0; j < m; ++j) {
          Eigen::VectorXd qj = q;
          qj[vars[std::size_t(j)]] += 1e-7;
          residual(qj, rPlus);
          jac.col(j) = (rPlus - r) / 1e-7;
        }
        const Eigen::MatrixXd h = jac.transpose() * jac;
        const Eigen::VectorXd g = jac.transpose() * r;
        bool improved = false;
        for (int tries = 0; tries < 8 && !improved; ++tries) {
          Eigen::MatrixXd damped = h;
          damped.diagonal().array() += lambda * (1.0 + h.diagonal().array());
          const Eigen::VectorXd step = -damped.ldlt().solve(g);
          Eigen::VectorXd trial = q;
          for (int j = 0; j < m; ++j) trial[vars[std::size_t(j)]] += step[j];
          residual(trial, rPlus);
          if (rPlus.squaredNorm() < cost) {
            q = trial;
            improved = true;
            lambda = std::max(lambda / 4, 1e-9);
          } else {
            lambda *= 8;
          }
        }
        residual(q, r);
        const double next = r.squaredNorm();
        const bool done = !improved || cost - next < 1e-14 * (1 + cost);
        cost = next;
        if (done) break;
      }
      return std::pair{q, cost};
    };
    // Restarts: from the posture so far, then with this limb's joints spread over their ranges.
    double bestCost = kInfinity;
    Eigen::VectorXd best = out.joints;
    for (int start = 0; start < 8; ++start) {
      Eigen::VectorXd q0 = out.joints;
      if (start > 0)
        for (const int v : vars) {
          const JointLimits& lim = model.variable(v).limits;
          const double lo = std::max(lim.lower, -kPi), hi = std::min(lim.upper, kPi);
          q0[v] = 0.7 * std::uniform_real_distribution<double>(lo, hi)(random);
        }
      auto [q, cost] = solveFrom(q0);
      if (cost < bestCost - 1e-9) {
        bestCost = cost;
        best = q;
      }
    }
    for (const int v : vars) out.joints[v] = best[v];
  }
  // Values within 0.01 rad of a multiple of π/4 are that multiple (what a person would write).
  for (const std::vector<int>& vars : limbVars)
    for (const int v : vars) {
      double& q = out.joints[v];
      const double snapped = std::round(q / (kPi / 4)) * (kPi / 4);
      if (std::abs(q - snapped) < 0.01) q = snapped;
    }
  // The figures, at the written values.
  place(out.joints);
  for (const detail::LimbAxes& l : limbs) {
    const Vector3 along = direction(l);
    out.worstDirection = std::max({out.worstDirection, angleBetweenVectors(upperDir(l), along),
                                   angleBetweenVectors(lowerDir(l), along)});
    out.worstFlexion = std::max(
        out.worstFlexion, angleBetweenVectors(flexing(l), l.arm ? forward : Vector3(-forward)));
  }
  return out;
}

}  // namespace retarget
