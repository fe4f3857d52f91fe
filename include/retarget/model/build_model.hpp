#pragma once
#include <algorithm>
// buildModel: from a ModelDescription (links and joints as in a URDF) to a Model. Validates
// the tree (one root, one parent per link, every joint's links exist, no cycle), merges fixed
// joints into bodies while keeping every link as a frame, resolves mimic chains into
// (variable, multiplier, offset), intersects limits across mimic couplings and merges masses.

#include <cmath>
#include <functional>
#include <string>
#include <vector>

#include "retarget/model/model.hpp"

namespace retarget {
namespace detail {

inline bool isFinite(const Pose& pose) {
  return pose.R.allFinite() && pose.p.allFinite();
}

/// Adds `part` (expressed in the body frame via body_M_part) to the running body inertial.
inline Inertial mergeInertial(const Inertial& body, const Inertial& part, const Pose& body_M_part) {
  if (part.mass <= 0.0) return body;
  const double mass = body.mass + part.mass;
  const Vector3 partCom = body_M_part.act(part.com);
  const Vector3 com = (body.mass * body.com + part.mass * partCom) / mass;
  // Parallel-axis theorem: I about a point shifted by d is I + m(|d|² 1 − d dᵀ).
  const auto shifted = [](const Matrix3& inertia, double m, const Vector3& d) -> Matrix3 {
    return inertia + m * (d.squaredNorm() * Matrix3::Identity() - d * d.transpose());
  };
  const Matrix3 partInertia = body_M_part.R * part.inertia * body_M_part.R.transpose();
  Inertial merged;
  merged.mass = mass;
  merged.com = com;
  merged.inertia = shifted(body.inertia, body.mass, body.com - com) +
                   shifted(partInertia, part.mass, partCom - com);
  return merged;
}

}  // namespace detail

inline Model buildModel(const ModelDescription& description, Base base) {
  const std::string where = description.source + ": ";
  const auto fail = [&](const std::string& what) { throw Error(where + what); };

  // --- Links and joints exist, are unique, and form one tree.
  std::map<std::string, int> linkIndex;
  for (std::size_t i = 0; i < description.links.size(); ++i) {
    const LinkDescription& link = description.links[i];
    if (link.name.empty()) fail("a link has an empty name");
    if (!linkIndex.emplace(link.name, static_cast<int>(i)).second)
      fail("link '" + link.name + "' is defined twice");
    const Inertial& in = link.inertial;
    if (!std::isfinite(in.mass) || in.mass < 0.0 || !in.com.allFinite() || !in.inertia.allFinite())
      fail("link '" + link.name + "' has an invalid inertial (mass must be finite and >= 0)");
  }
  if (description.links.empty()) fail("the robot has no links");

  const std::size_t linkCount = description.links.size();
  std::vector<int> parentJoint(linkCount, -1);
  std::vector<std::vector<int>> childJoints(linkCount);
  std::map<std::string, int> jointIndex;
  for (std::size_t j = 0; j < description.joints.size(); ++j) {
    const JointDescription& joint = description.joints[j];
    const std::string jname = "joint '" + joint.name + "'";
    if (joint.name.empty()) fail("a joint has an empty name");
    if (!jointIndex.emplace(joint.name, static_cast<int>(j)).second)
      fail(jname + " is defined twice");
    const auto parent = linkIndex.find(joint.parent);
    const auto child = linkIndex.find(joint.child);
    if (parent == linkIndex.end())
      fail(jname + " names parent link '" + joint.parent + "', which does not exist");
    if (child == linkIndex.end())
      fail(jname + " names child link '" + joint.child + "', which does not exist");
    if (parent->second == child->second)
      fail(jname + " connects link '" + joint.parent + "' to itself");
    int& slot = parentJoint[child->second];
    if (slot >= 0)
      fail("link '" + joint.child + "' is the child of two joints, '" +
           description.joints[slot].name + "' and '" + joint.name + "'");
    slot = static_cast<int>(j);
    childJoints[parent->second].push_back(static_cast<int>(j));
    if (!detail::isFinite(joint.origin) || !isRotation(joint.origin.R))
      fail(jname + " has an invalid origin");
    if (joint.type != JointType::Fixed) {
      if (!joint.axis.allFinite() || joint.axis.norm() < 1e-12)
        fail(jname + " has a zero or non-finite axis");
      const JointLimits& l = joint.limits;
      if (std::isnan(l.lower) || std::isnan(l.upper) || l.lower > l.upper)
        fail(jname + " has lower limit above upper limit");
      if (std::isnan(l.velocity) || l.velocity < 0.0)
        fail(jname + " has a negative velocity limit");
    }
  }

  std::vector<int> roots;
  for (std::size_t i = 0; i < linkCount; ++i)
    if (parentJoint[i] < 0) roots.push_back(static_cast<int>(i));
  if (roots.size() != 1) {
    std::string names;
    for (const int r : roots)
      names += (names.empty() ? "'" : ", '") + description.links[r].name + "'";
    fail(roots.empty() ? std::string("the links form a cycle: no root link")
                       : "the robot has " + std::to_string(roots.size()) + " root links (" + names +
                             "); a kinematic tree has exactly one");
  }

  Model model;
  model.name_ = description.name;
  model.source_ = description.source;
  model.base_ = base;

  // --- Depth-first walk from the root: a moving joint opens a body, a fixed joint adds a frame
  // to the current body. Depth-first order keeps each subtree contiguous.
  std::vector<int> bodyOfJoint(description.joints.size(), -1);
  std::vector<char> visited(linkCount, 0);
  const auto addFrame = [&](int link, int body, const Pose& body_M_frame) {
    const LinkDescription& l = description.links[link];
    visited[link] = 1;
    model.frameByName_[l.name] = model.frameCount();
    model.frames_.push_back({l.name, body, body_M_frame, l.inertial, l.collisions});
    Body& b = model.bodies_[body];
    b.inertial = detail::mergeInertial(b.inertial, l.inertial, body_M_frame);
  };
  std::function<void(int, int, const Pose&)> visit = [&](int link, int body,
                                                         const Pose& body_M_link) {
    for (const int j : childJoints[link]) {
      const JointDescription& joint = description.joints[j];
      const int child = linkIndex.at(joint.child);
      const Pose body_M_joint = body_M_link * joint.origin;
      if (joint.type == JointType::Fixed) {
        addFrame(child, body, body_M_joint);
        visit(child, body, body_M_joint);
        continue;
      }
      Body b;
      b.name = joint.child;
      b.parent = body;
      b.joint = joint.name;
      b.type = joint.type;
      b.parent_M_joint = body_M_joint;
      b.axis = joint.axis.normalized();
      for (int k = 0; k < 3; ++k)
        if (std::abs(b.axis[k]) == 1.0) {
          b.axisIndex = k;
          b.axisSign = b.axis[k];
        }
      b.originTranslationOnly = body_M_joint.R == Matrix3::Identity();
      const int index = model.bodyCount();
      bodyOfJoint[j] = index;
      model.bodies_.push_back(b);
      addFrame(child, index, Pose::identity());
      visit(child, index, Pose::identity());
    }
  };
  {
    Body root;
    root.name = description.links[roots[0]].name;
    model.bodies_.push_back(root);
    addFrame(roots[0], 0, Pose::identity());
    visit(roots[0], 0, Pose::identity());
  }
  for (std::size_t i = 0; i < linkCount; ++i)
    if (!visited[i])
      fail("link '" + description.links[i].name + "' is on a cycle, not reachable from the root");

  // --- Variables: one per moving joint that is not a mimic, in body order.
  const auto& joints = description.joints;
  for (int b = 1; b < model.bodyCount(); ++b) {
    Body& body = model.bodies_[b];
    const JointDescription& joint = joints[jointIndex.at(body.joint)];
    if (!joint.mimic.joint.empty()) continue;
    body.variable = model.variableCount();
    model.variableByName_[joint.name] = body.variable;
    model.variables_.push_back({joint.name, joint.type, joint.limits, b});
  }
  // Mimic joints: follow the chain to an independent joint, composing the affine maps.
  for (int b = 1; b < model.bodyCount(); ++b) {
    Body& body = model.bodies_[b];
    if (body.variable >= 0) continue;
    double multiplier = 1.0, offset = 0.0;
    const JointDescription* joint = &joints[jointIndex.at(body.joint)];
    for (std::size_t hops = 0; !joint->mimic.joint.empty(); ++hops) {
      const std::string jname = "joint '" + joint->name + "'";
      if (hops > joints.size()) fail("mimic joints form a cycle through " + jname);
      if (!std::isfinite(joint->mimic.multiplier) || !std::isfinite(joint->mimic.offset))
        fail(jname + " has a non-finite mimic multiplier or offset");
      const auto target = jointIndex.find(joint->mimic.joint);
      if (target == jointIndex.end())
        fail(jname + " mimics joint '" + joint->mimic.joint + "', which does not exist");
      // position = m₁ · (m₂ · s + o₂) + o₁
      offset += multiplier * joint->mimic.offset;
      multiplier *= joint->mimic.multiplier;
      joint = &joints[target->second];
      if (joint->type == JointType::Fixed)
        fail(jname + " mimics joint '" + joint->name + "', which is fixed");
    }
    body.variable = model.variableIndex(joint->name);
    body.multiplier = multiplier;
    body.offset = offset;
    // The mimic joint's own limits bound the variable: lower ≤ m s + o ≤ upper.
    const JointLimits& own = joints[jointIndex.at(body.joint)].limits;
    JointLimits& limits = model.variables_[body.variable].limits;
    if (multiplier != 0.0) {
      double lo = (own.lower - offset) / multiplier, hi = (own.upper - offset) / multiplier;
      if (multiplier < 0.0) std::swap(lo, hi);
      limits.lower = std::max(limits.lower, lo);
      limits.upper = std::min(limits.upper, hi);
      limits.velocity = std::min(limits.velocity, own.velocity / std::abs(multiplier));
      if (limits.lower > limits.upper)
        fail("joint '" + body.joint + "' mimics joint '" + joint->name +
             "' but their limits leave no common range");
    }
  }

  // --- Subtree masses (children follow parents, so one backward pass suffices).
  for (Body& b : model.bodies_) {
    b.subtreeMass = b.inertial.mass;
    model.totalMass_ += b.inertial.mass;
  }
  for (int b = model.bodyCount() - 1; b > 0; --b)
    model.bodies_[model.bodies_[b].parent].subtreeMass += model.bodies_[b].subtreeMass;
  std::vector<int> depth(model.bodies_.size(), 0);
  for (std::size_t b = 1; b < model.bodies_.size(); ++b) {
    depth[b] = depth[std::size_t(model.bodies_[b].parent)] + 1;
    model.bodiesByDepth_.push_back(int(b));
  }
  std::stable_sort(model.bodiesByDepth_.begin(), model.bodiesByDepth_.end(),
                   [&](int a, int b) { return depth[std::size_t(a)] < depth[std::size_t(b)]; });
  return model;
}

}  // namespace retarget
