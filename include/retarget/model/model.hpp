#pragma once
// The immutable robot model (design.md §3): a kinematic tree of rigid bodies in topological order
// (a parent's index is below its children's), one moving joint per body, and every URDF link
// kept as a named frame on the body it is rigidly attached to. Fixed joints are merged away, so
// kinematics walks only moving joints, yet `l_sole` or a sensor frame stays addressable.
//
// Coordinates: the configuration is the base pose plus s ∈ Rⁿ, one entry per independent
// joint ("variable"). A mimic joint has no variable of its own: its position is
// multiplier · s[variable] + offset. The velocity is ν = (v_B, ω_B, ṡ) for a floating base,
// v_B and ω_B world-aligned (the base origin's velocity and the base angular velocity), and
// ν = ṡ for a fixed base.

#include <map>
#include <string>
#include <utility>
#include <vector>

#include "retarget/core/error.hpp"
#include "retarget/model/description.hpp"

namespace retarget {

enum class Base { Fixed, Floating };

class Model;
/// Builds a Model from a description (defined in build_model.hpp). Throws Error naming the
/// link or joint at fault.
Model buildModel(const ModelDescription& description, Base base);

/// One rigid body: the URDF link that starts it plus every link fixed to it.
struct Body {
  std::string name;  // the URDF link that starts the body
  int parent = -1;   // parent body; -1 for the root
  // The joint that moves this body relative to its parent (unused for the root).
  std::string joint;
  JointType type = JointType::Fixed;
  Pose parent_M_joint;             // parent body frame → joint frame at zero position
  Vector3 axis = Vector3::Zero();  // unit, in the joint frame (which is the body frame)
  // Derived from the above for the hot path: most URDF axes are ±x, ±y or ±z and most joint
  // origins have no rotation, which spares two thirds of the FK flops.
  int axisIndex = -1;  // k when axis = axisSign · e_k exactly, else −1
  double axisSign = 1.0;
  bool originTranslationOnly = false;  // parent_M_joint.R is the identity
  int variable = -1;                   // independent coordinate driving the joint
  double multiplier = 1.0;             // joint position = multiplier · s[variable] + offset
  double offset = 0.0;
  Inertial inertial;         // merged over the body's links, in the body frame
  double subtreeMass = 0.0;  // this body and all its descendants
};

/// A named frame: every URDF link is one, attached rigidly to a body.
struct Frame {
  std::string name;
  int body = 0;
  Pose body_M_frame;
  Inertial inertial;                       // the link's own inertial, in the link frame
  std::vector<CollisionShape> collisions;  // the link's, in the link frame
};

/// An independent joint coordinate.
struct Variable {
  std::string name;  // the URDF joint
  JointType type = JointType::Revolute;
  JointLimits limits;  // intersected with the limits of every joint that mimics it
  int body = -1;       // the body this joint moves
};

class Model {
 public:
  const std::string& name() const { return name_; }
  const std::string& source() const { return source_; }
  Base base() const { return base_; }
  bool floatingBase() const { return base_ == Base::Floating; }

  const std::vector<Body>& bodies() const { return bodies_; }
  /// The moving bodies (1 … bodyCount() − 1) by depth in the tree, then by index: each after
  /// its parent, and siblings' subtrees interleaved (forward kinematics' order).
  const std::vector<int>& bodiesByDepth() const { return bodiesByDepth_; }
  const std::vector<Frame>& frames() const { return frames_; }
  const std::vector<Variable>& variables() const { return variables_; }
  const Body& body(int i) const { return bodies_[i]; }
  const Frame& frame(int i) const { return frames_[i]; }
  const Variable& variable(int i) const { return variables_[i]; }

  int bodyCount() const { return static_cast<int>(bodies_.size()); }
  int frameCount() const { return static_cast<int>(frames_.size()); }
  /// Number of independent joint coordinates n (size of s).
  int variableCount() const { return static_cast<int>(variables_.size()); }
  /// Velocity variables in the base part of ν: 6 floating, 0 fixed.
  int baseDofs() const { return floatingBase() ? 6 : 0; }
  /// Size of ν.
  int nv() const { return baseDofs() + variableCount(); }
  /// Column of ν that holds ṡ[variable].
  int column(int variable) const { return baseDofs() + variable; }
  double totalMass() const { return totalMass_; }

  /// Index of a frame (URDF link), or -1.
  int findFrame(const std::string& name) const { return find(frameByName_, name); }
  /// Index of a variable (URDF joint that is neither fixed nor a mimic), or -1.
  int findVariable(const std::string& name) const { return find(variableByName_, name); }
  /// As findFrame, but an absent name is an Error that names it.
  int frameIndex(const std::string& name) const {
    const int i = findFrame(name);
    if (i < 0) throw Error(source_ + ": robot '" + name_ + "' has no link named '" + name + "'");
    return i;
  }
  int variableIndex(const std::string& name) const {
    const int i = findVariable(name);
    if (i < 0)
      throw Error(source_ + ": robot '" + name_ + "' has no independent joint named '" + name +
                  "'");
    return i;
  }

 private:
  friend Model buildModel(const ModelDescription&, Base);
  static int find(const std::map<std::string, int>& index, const std::string& name) {
    const auto it = index.find(name);
    return it == index.end() ? -1 : it->second;
  }

  std::string name_, source_;
  Base base_ = Base::Fixed;
  std::vector<Body> bodies_;
  std::vector<int> bodiesByDepth_;
  std::vector<Frame> frames_;
  std::vector<Variable> variables_;
  std::map<std::string, int> frameByName_, variableByName_;
  double totalMass_ = 0.0;
};

}  // namespace retarget
