#pragma once
// URDF → Model, through urdfdom (the one compiled dependency of the model layer; link
// retarget::urdf). urdfdom parses and validates the XML and skips elements it does not know
// (<gazebo>, <transmission>, <sensor>, Drake's <frame>); its diagnostics, which it would print,
// are captured and put into the Error, prefixed with the file name.

#include <console_bridge/console.h>
#include <tinyxml2.h>
#include <urdf_parser/urdf_parser.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <map>
#include <mutex>
#include <sstream>
#include <string>

#include "retarget/model/build_model.hpp"
#include "retarget/model/detail/mesh_file.hpp"

namespace retarget {
namespace detail {

/// Collects urdfdom's console_bridge messages while a parse runs.
class UrdfDiagnostics : public console_bridge::OutputHandler {
 public:
  void log(const std::string& text, console_bridge::LogLevel level, const char*, int) override {
    if (level >= console_bridge::CONSOLE_BRIDGE_LOG_ERROR)
      messages += (messages.empty() ? "" : "; ") + text;
  }
  std::string messages;
};

inline Pose toPose(const urdf::Pose& pose) {
  double x, y, z, w;
  pose.rotation.getQuaternion(x, y, z, w);
  Pose out;
  out.R = Quaternion(w, x, y, z).normalized().toRotationMatrix();
  out.p = Vector3(pose.position.x, pose.position.y, pose.position.z);
  return out;
}

/// Joint names in the order the file lists them (urdfdom keeps them in a name-sorted map), so
/// that a model's variables follow the file, as users expect of CSV columns. Also checks, before
/// urdfdom sees the text, that it is well-formed XML (urdfdom parses with TinyXML 1, which reads
/// past the end of some malformed documents: a heap overflow found by fuzzing) and that the
/// joints form a tree (urdfdom rejects a loop or a link with two parents too, but leaks the
/// links it had connected, also found by fuzzing); both messages name the line.
inline std::map<std::string, int> scanJoints(const std::string& xml, const std::string& source) {
  std::map<std::string, int> order;
  tinyxml2::XMLDocument doc;
  if (doc.Parse(xml.c_str(), xml.size()) != tinyxml2::XML_SUCCESS)
    throw Error(source + ":" + std::to_string(doc.ErrorLineNum()) +
                ": not a valid URDF: malformed XML (" + doc.ErrorName() + ")");
  const tinyxml2::XMLElement* robot = doc.FirstChildElement("robot");
  if (!robot) return order;
  std::map<std::string, std::pair<std::string, int>> parentOf;  // child link → (parent, line)
  int i = 0;
  for (const auto* e = robot->FirstChildElement("joint"); e; e = e->NextSiblingElement("joint")) {
    if (const char* name = e->Attribute("name")) order.emplace(name, i++);
    const auto* parent = e->FirstChildElement("parent");
    const auto* child = e->FirstChildElement("child");
    const char* p = parent ? parent->Attribute("link") : nullptr;
    const char* c = child ? child->Attribute("link") : nullptr;
    if (!p || !c) continue;  // urdfdom reports the missing element
    const std::string at = source + ":" + std::to_string(e->GetLineNum()) + ": joint '" +
                           (e->Attribute("name") ? e->Attribute("name") : "") + "'";
    if (!parentOf.emplace(c, std::make_pair(std::string(p), e->GetLineNum())).second)
      throw Error(at + ": link '" + c + "' already has a parent joint (line " +
                  std::to_string(parentOf[c].second) + "): URDF links form a tree");
  }
  for (const auto& [link, parent] : parentOf) {  // walk up: more steps than joints is a loop
    std::string at = link;
    for (std::size_t steps = 0;; ++steps) {
      const auto up = parentOf.find(at);
      if (up == parentOf.end()) break;
      if (steps > parentOf.size())
        throw Error(source + ":" + std::to_string(parent.second) + ": link '" + link +
                    "' is its own ancestor: the joints form a loop, URDF links form a tree");
      at = up->second.first;
    }
  }
  return order;
}

}  // namespace detail

/// Parses URDF text into a ModelDescription. `source` names the text in error messages;
/// `directory`, where the URDF is, is where its collision meshes are looked for (a relative
/// file name beside it, `package://NAME/...` in the nearest directory above called NAME): a
/// mesh found (STL or OBJ) becomes a shape with its vertices, one not found or not readable is
/// left out (meshes only outline soles; they never change the kinematics).
inline ModelDescription urdfDescriptionFromString(const std::string& xml,
                                                  const std::string& source = "<urdf string>",
                                                  const std::filesystem::path& directory = {}) {
  const std::map<std::string, int> order = detail::scanJoints(xml, source);
  urdf::ModelInterfaceSharedPtr urdf;
  std::string diagnostics;
  {
    static std::mutex consoleMutex;  // console_bridge's handler is process-global
    const std::lock_guard<std::mutex> lock(consoleMutex);
    detail::UrdfDiagnostics collector;
    console_bridge::useOutputHandler(&collector);
    urdf = urdf::parseURDF(xml);
    console_bridge::restorePreviousOutputHandler();
    diagnostics = collector.messages;
  }
  if (!urdf)
    throw Error(source + ": not a valid URDF" + (diagnostics.empty() ? "" : ": " + diagnostics));

  ModelDescription d;
  d.name = urdf->getName();
  d.source = source;
  for (const auto& [name, link] : urdf->links_) {
    LinkDescription l;
    l.name = name;
    if (link->inertial) {
      const urdf::Inertial& in = *link->inertial;
      const Pose origin = detail::toPose(in.origin);
      Matrix3 inertia;
      inertia << in.ixx, in.ixy, in.ixz, in.ixy, in.iyy, in.iyz, in.ixz, in.iyz, in.izz;
      l.inertial.mass = in.mass;
      l.inertial.com = origin.p;
      l.inertial.inertia = origin.R * inertia * origin.R.transpose();
    }
    for (const auto& c : link->collision_array) {
      if (!c || !c->geometry) continue;
      CollisionShape shape;
      shape.link_M_shape = detail::toPose(c->origin);
      switch (c->geometry->type) {
        case urdf::Geometry::BOX: {
          const auto& box = static_cast<const urdf::Box&>(*c->geometry);
          shape.type = CollisionShape::Type::Box;
          shape.size = 0.5 * Vector3(box.dim.x, box.dim.y, box.dim.z);
          break;
        }
        case urdf::Geometry::SPHERE:
          shape.type = CollisionShape::Type::Sphere;
          shape.size.x() = static_cast<const urdf::Sphere&>(*c->geometry).radius;
          break;
        case urdf::Geometry::CYLINDER: {
          const auto& cylinder = static_cast<const urdf::Cylinder&>(*c->geometry);
          shape.type = CollisionShape::Type::Cylinder;
          shape.size = Vector3(cylinder.radius, 0.5 * cylinder.length, 0.0);
          break;
        }
        case urdf::Geometry::MESH: {
          const auto& mesh = static_cast<const urdf::Mesh&>(*c->geometry);
          const std::filesystem::path file = detail::resolveMeshFile(mesh.filename, directory);
          if (file.empty()) continue;
          try {
            shape.vertices = detail::readMeshVertices(file);
          } catch (const Error&) {
            continue;
          }
          const Vector3 scale(mesh.scale.x, mesh.scale.y, mesh.scale.z);
          for (Vector3& v : shape.vertices) v = v.cwiseProduct(scale);
          shape.type = CollisionShape::Type::Mesh;
          break;
        }
        default:
          continue;
      }
      l.collisions.push_back(shape);
    }
    d.links.push_back(l);
  }
  for (const auto& [name, joint] : urdf->joints_) {
    JointDescription j;
    j.name = name;
    j.parent = joint->parent_link_name;
    j.child = joint->child_link_name;
    j.origin = detail::toPose(joint->parent_to_joint_origin_transform);
    j.axis = Vector3(joint->axis.x, joint->axis.y, joint->axis.z);
    switch (joint->type) {
      case urdf::Joint::REVOLUTE:
        j.type = JointType::Revolute;
        break;
      case urdf::Joint::CONTINUOUS:
        j.type = JointType::Continuous;
        break;
      case urdf::Joint::PRISMATIC:
        j.type = JointType::Prismatic;
        break;
      case urdf::Joint::FIXED:
        j.type = JointType::Fixed;
        break;
      case urdf::Joint::FLOATING:
      case urdf::Joint::PLANAR:
      default:
        throw Error(
            source + ": joint '" + name +
            "' has a type (floating, planar or unknown) "
            "that retarget does not support; a floating base is chosen with Base::Floating");
    }
    if (joint->limits && j.type != JointType::Fixed) {
      const urdf::JointLimits& lim = *joint->limits;
      if (j.type != JointType::Continuous) {
        j.limits.lower = lim.lower;
        j.limits.upper = lim.upper;
      }
      // URDF writes 0 for "not given"; a literal zero would freeze the joint, so 0 means none.
      if (lim.velocity > 0.0) j.limits.velocity = lim.velocity;
      if (lim.effort > 0.0) j.limits.effort = lim.effort;
    }
    if (joint->mimic) {
      j.mimic.joint = joint->mimic->joint_name;
      j.mimic.multiplier = joint->mimic->multiplier;
      j.mimic.offset = joint->mimic->offset;
    }
    d.joints.push_back(j);
  }
  const auto rank = [&](const JointDescription& j) {
    const auto it = order.find(j.name);
    return it == order.end() ? static_cast<int>(order.size()) : it->second;
  };
  std::stable_sort(d.joints.begin(), d.joints.end(),
                   [&](const auto& a, const auto& b) { return rank(a) < rank(b); });
  return d;
}

/// Reads a URDF file into a ModelDescription.
inline ModelDescription urdfDescriptionFromFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw Error(path + ": cannot open URDF file");
  std::ostringstream text;
  text << in.rdbuf();
  return urdfDescriptionFromString(text.str(), path, std::filesystem::path(path).parent_path());
}

/// Loads a URDF file as a Model. The base type is the caller's choice: a URDF does not say
/// whether its root link is bolted down (Baxter's pedestal) or floating (a humanoid's pelvis).
inline Model loadUrdf(const std::string& path, Base base) {
  return buildModel(urdfDescriptionFromFile(path), base);
}

/// As loadUrdf, from URDF text.
inline Model loadUrdfString(const std::string& xml, Base base,
                            const std::string& source = "<urdf string>") {
  return buildModel(urdfDescriptionFromString(xml, source), base);
}

}  // namespace retarget
