#pragma once
// A robot as the URDF describes it: named links with inertials, joints between them. This is
// the plain-data input of buildModel (model.hpp); the URDF loader fills it from a file and the
// model generators fill it in code, so the model builder never depends on a parser.

#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include "retarget/model/pose.hpp"

namespace retarget {

enum class JointType { Revolute, Continuous, Prismatic, Fixed };

inline const char* toString(JointType type) {
  switch (type) {
    case JointType::Revolute:
      return "revolute";
    case JointType::Continuous:
      return "continuous";
    case JointType::Prismatic:
      return "prismatic";
    case JointType::Fixed:
      return "fixed";
  }
  return "unknown";
}

inline constexpr double kInfinity = std::numeric_limits<double>::infinity();

/// Joint limits in SI units (rad or m; rad/s or m/s; N·m or N). An absent limit is infinite.
struct JointLimits {
  double lower = -kInfinity;
  double upper = kInfinity;
  double velocity = kInfinity;
  double effort = kInfinity;

  /// Whether s is on a position limit: within 1e-9 · (1 + |s|) of it, the round-off of a
  /// clamped and integrated coordinate (what the summaries and the report count as a contact).
  bool touches(double s) const {
    const double margin = 1e-9 * (1 + std::abs(s));
    return s <= lower + margin || s >= upper - margin;
  }
};

/// Mass properties of one link: mass, centre of mass in the link frame, rotational inertia about
/// the centre of mass expressed in the link frame.
struct Inertial {
  double mass = 0.0;
  Vector3 com = Vector3::Zero();
  Matrix3 inertia = Matrix3::Zero();
};

/// A primitive collision shape of a link, in the link frame (URDF <collision>, MJCF geoms that
/// collide): what a drafted mapping reads a sole from (init_map/sole_guess.hpp). Meshes are not
/// kept: their files are not read.
struct CollisionShape {
  enum class Type { Box, Sphere, Cylinder, Capsule, Mesh };
  Type type = Type::Box;
  Pose link_M_shape;
  /// Box: half extents. Sphere: radius. Cylinder and capsule: radius, half length along the
  /// shape's z (a capsule's without its caps).
  Vector3 size = Vector3::Zero();
  /// Mesh: its vertices in the shape's frame, scaled (a URDF mesh whose file was found).
  std::vector<Vector3> vertices;
};

struct LinkDescription {
  std::string name;
  Inertial inertial;  // mass 0 for a massless frame (a sole, a sensor)
  std::vector<CollisionShape> collisions;
};

/// A mimic joint's position is multiplier · position(joint) + offset.
struct MimicDescription {
  std::string joint;  // empty: not a mimic joint
  double multiplier = 1.0;
  double offset = 0.0;
};

struct JointDescription {
  std::string name;
  JointType type = JointType::Fixed;
  std::string parent;               // parent link name
  std::string child;                // child link name
  Pose origin;                      // parent link frame → joint frame at zero position
  Vector3 axis = Vector3::UnitX();  // in the joint frame; normalised by buildModel
  JointLimits limits;
  MimicDescription mimic;
};

struct ModelDescription {
  std::string name;
  std::vector<LinkDescription> links;
  std::vector<JointDescription> joints;
  std::string source = "<memory>";  // file the description came from, for error messages
};

}  // namespace retarget
