#pragma once
// MJCF (MuJoCo's XML) → Model, with tinyxml2 (link retarget::urdf, which brings it). Reads what
// the kinematics and the mass properties depend on: bodies and frames, hinge and slide joints
// (several in one body, anchors off the body origin, `ref`), the free joint, the five ways of
// writing an orientation under <compiler angle eulerseq>, default classes and childclass,
// explicit inertials and the inertia of primitive geoms where MuJoCo infers it, joint ranges
// (autolimits), joint equalities with a linear polynomial as mimic joints, and sites as frames.
// <include> is expanded as MuJoCo expands it (detail/mjcf_include.hpp). Whatever else would
// change the kinematics (ball joints, loop closures, <attach>, <replicate>, composites) is an
// error that names the element and its line (in the included file, for an included one); what
// does not (actuators, sensors, assets, contacts, tendons, visual settings) is ignored.
//
// Names: every body is a link of its name ("body<id>" when unnamed, id in MuJoCo's order),
// every named site a link fixed to its body; a joint whose anchor is off its body's origin,
// and every joint but the last of a body, ends on a massless link named "<body>@<joint>".
// Static top-level bodies beside a floating robot (MuJoCo's scenery, Apollo's `world_link`)
// are left out; a fixed-base robot hangs from a link named "world".

#include <tinyxml2.h>

#include <Eigen/Eigenvalues>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "retarget/model/build_model.hpp"
#include "retarget/model/detail/mjcf_attributes.hpp"
#include "retarget/model/detail/mjcf_geom.hpp"
#include "retarget/model/detail/mjcf_include.hpp"

namespace retarget {

/// An MJCF file's robot: its description and the base its file implies (a free joint on the
/// top-level body: floating; none: fixed to the world).
struct MjcfDescription {
  ModelDescription description;
  Base base = Base::Fixed;
};

namespace detail::mjcf {

class Reader {
 public:
  explicit Reader(std::string source) : source_(std::move(source)) {}

  MjcfDescription read(const tinyxml2::XMLElement* root) {
    if (const char* model = root->Attribute("model")) result_.description.name = model;
    result_.description.source = source_;
    static const std::set<std::string> ignored = {
        "option",  "size",   "visual",   "statistic", "extension", "custom",    "asset",
        "contact", "tendon", "actuator", "sensor",    "keyframe",  "deformable"};
    const tinyxml2::XMLElement* world = nullptr;
    std::vector<const tinyxml2::XMLElement*> equalities;
    for (const auto* e = root->FirstChildElement(); e; e = e->NextSiblingElement()) {
      const std::string tag = e->Name();
      if (tag == "compiler")
        readCompiler(e, source_, compiler_);
      else if (tag == "default")
        defaults_.read(e, source_);
      else if (tag == "worldbody") {
        if (world) throw Error(at(source_, e) + ": a second <worldbody>");
        world = e;
      } else if (tag == "equality")
        equalities.push_back(e);
      else if (!ignored.count(tag))
        throw Error(at(source_, e) + ": unknown or unsupported element");
    }
    if (!world) throw Error(source_ + ": no <worldbody>");
    readWorld(world);
    for (const auto* eq : equalities) readEquality(eq);
    applyMassSettings();
    return result_;
  }

 private:
  Resolved resolve(const tinyxml2::XMLElement* e, int cls) const {
    if (const char* name = e->Attribute("class")) cls = defaults_.find(name, at(source_, e));
    return {e, cls, &defaults_, at(source_, e), nullptr};
  }
  Resolved plain(const tinyxml2::XMLElement* e) const { return {e, 0, nullptr, at(source_, e)}; }
  int childClass(const tinyxml2::XMLElement* e, int cls) const {
    const char* c = e->Attribute("childclass");
    return c ? defaults_.find(c, at(source_, e)) : cls;
  }

  static bool hasJoint(const tinyxml2::XMLElement* e) {
    for (const auto* c = e->FirstChildElement(); c; c = c->NextSiblingElement()) {
      const std::string tag = c->Name();
      if (tag == "joint" || tag == "freejoint") return true;
      if ((tag == "body" || tag == "frame") && hasJoint(c)) return true;
    }
    return false;
  }
  bool isFree(const tinyxml2::XMLElement* body, int cls) const {
    for (const auto* c = body->FirstChildElement(); c; c = c->NextSiblingElement()) {
      const std::string tag = c->Name();
      if (tag == "freejoint") return true;
      if (tag == "joint") {
        const char* type = resolve(c, cls).get("type");
        if (type && std::string(type) == "free") return true;
      }
    }
    return false;
  }

  /// Top-level bodies (through frames) with their pose in the world and class.
  struct Placed {
    const tinyxml2::XMLElement* body;
    Pose world_M_parent;
    int cls;
  };
  void topLevel(const tinyxml2::XMLElement* e, const Pose& world_M_e, int cls,
                std::vector<Placed>& out) const {
    for (const auto* c = e->FirstChildElement(); c; c = c->NextSiblingElement()) {
      const std::string tag = c->Name();
      if (tag == "body") out.push_back({c, world_M_e, cls});
      if (tag == "frame")
        topLevel(c, world_M_e * pose(plain(c), compiler_), childClass(c, cls), out);
    }
  }

  void readWorld(const tinyxml2::XMLElement* world) {
    std::vector<Placed> bodies;
    topLevel(world, Pose::identity(), childClass(world, 0), bodies);
    std::vector<const Placed*> free;
    for (const Placed& b : bodies)
      if (isFree(b.body, childClass(b.body, b.cls))) free.push_back(&b);
    if (free.size() > 1)
      throw Error(at(source_, free[1]->body) +
                  ": a second body with a free joint (the first at line " +
                  std::to_string(free[0]->body->GetLineNum()) + "): one floating robot per file");
    // Body ids as MuJoCo numbers them (depth first in file order, the world 0), for the
    // names of unnamed bodies.
    int id = 0;
    countBodies(world, id);
    if (free.size() == 1) {
      result_.base = Base::Floating;
      for (const Placed& b : bodies)
        if (&b != free[0] && hasJoint(b.body))
          throw Error(
              at(source_, b.body) +
              ": a second mechanism beside the floating robot (its top-level body is at line " +
              std::to_string(free[0]->body->GetLineNum()) + "): one robot per file");
      addBody(*free[0], "");
      return;
    }
    result_.base = Base::Fixed;
    result_.description.links.push_back({"world", {}, {}});
    walkChildren(world, "world", Pose::identity(), childClass(world, 0), nullptr);
  }

  void countBodies(const tinyxml2::XMLElement* e, int& id) {
    for (const auto* c = e->FirstChildElement(); c; c = c->NextSiblingElement()) {
      const std::string tag = c->Name();
      if (tag == "body") bodyIds_[c] = ++id;
      if (tag == "body" || tag == "frame") countBodies(c, id);
    }
  }

  std::string bodyName(const tinyxml2::XMLElement* body) const {
    if (const char* n = body->Attribute("name")) return n;
    return "body" + std::to_string(bodyIds_.at(body));
  }

  /// Adds a body as a link, the joints that move it from `parentLink` (none: a fixed joint),
  /// and its subtree. An empty parent makes it the root (the floating body).
  void addBody(const Placed& placed, const std::string& parentLink) {
    const tinyxml2::XMLElement* e = placed.body;
    const int cls = childClass(e, placed.cls);
    const std::string name = bodyName(e);
    const Pose parent_M_body = placed.world_M_parent * pose(plain(e), compiler_);

    LinkDescription link{name, {}, {}};
    bodyLinks_.insert(name);
    std::vector<const tinyxml2::XMLElement*> joints;
    const tinyxml2::XMLElement* inertial = nullptr;
    for (const auto* c = e->FirstChildElement(); c; c = c->NextSiblingElement()) {
      const std::string tag = c->Name();
      if (tag == "joint" || tag == "freejoint") joints.push_back(c);
      if (tag == "inertial") {
        if (inertial) throw Error(at(source_, c) + ": a second <inertial>");
        inertial = c;
      }
    }
    const std::size_t linkIndex = result_.description.links.size();
    result_.description.links.push_back(link);
    Inertial& in = result_.description.links[linkIndex].inertial;
    if (inertial) in = readInertial(inertial);
    const bool fromGeoms =
        compiler_.inertiaFromGeom == Compiler::InertiaFromGeom::True ||
        (compiler_.inertiaFromGeom == Compiler::InertiaFromGeom::Auto && !inertial);
    Inertial geoms;
    walkChildren(e, name, Pose::identity(), cls, fromGeoms ? &geoms : nullptr);
    if (fromGeoms) result_.description.links[linkIndex].inertial = geoms;

    if (parentLink.empty()) {  // the floating body: its free joint is the model's base
      if (joints.size() != 1)
        throw Error(at(source_, e) + ": a free joint must be its body's only joint");
      return;
    }
    addJoints(name, cls, joints, parentLink, parent_M_body);
  }

  /// The joints of one body, in file order, each applied in the body frame as moved by the ones
  /// before it: joint k turns about its axis through its anchor p_k, so the chain is
  /// parent_M_body · Π_k (T(p_k) · motion_k · T(−p_k)), with massless links between.
  void addJoints(const std::string& name, int cls,
                 const std::vector<const tinyxml2::XMLElement*>& joints,
                 const std::string& parentLink, const Pose& parent_M_body) {
    if (joints.empty()) {
      JointDescription fixed;
      fixed.name = name + "@weld";
      fixed.type = JointType::Fixed;
      fixed.parent = parentLink;
      fixed.child = name;
      fixed.origin = parent_M_body;
      result_.description.joints.push_back(fixed);
      return;
    }
    std::string from = parentLink;
    Pose from_M_next = parent_M_body;  // from the last link to the next joint's anchor, less p_k
    for (std::size_t k = 0; k < joints.size(); ++k) {
      const Resolved j = resolve(joints[k], cls);
      const std::string tag = joints[k]->Name();
      const char* typeText = tag == "freejoint" ? "free" : j.get("type");
      const std::string type = typeText ? typeText : "hinge";
      if (type == "free")
        throw Error(j.where + ": a free joint on a body that is not top-level ('" + name + "')");
      if (type == "ball")
        throw Error(j.where + ": ball joints are not supported (retarget's joints have one axis)");
      if (type != "hinge" && type != "slide")
        throw Error(j.where + ": unknown joint type '" + type + "'");
      JointDescription d;
      d.name = joints[k]->Attribute("name") ? joints[k]->Attribute("name")
                                            : name + "_joint" + std::to_string(k);
      const Vector3 anchor = j.vector("pos", Vector3::Zero());
      const Vector3 axis = j.vector("axis", Vector3::UnitZ());
      if (!(axis.norm() > 1e-14)) throw Error(j.where + ": a zero joint axis");
      d.axis = axis.normalized();
      const bool hinge = type == "hinge";
      const double unit = hinge && compiler_.degrees ? M_PI / 180.0 : 1.0;
      const double ref = j.number("ref", 0.0) * unit;
      // The body sits at its modelled pose when the joint is at `ref`: motion(q − ref).
      Pose refMotion;
      if (hinge)
        refMotion.R = Eigen::AngleAxisd(-ref, d.axis).toRotationMatrix();
      else
        refMotion.p = -ref * d.axis;
      d.origin = from_M_next * Pose{Matrix3::Identity(), anchor} * refMotion;
      d.parent = from;
      d.limits = readLimits(j, hinge, unit, d.type);
      joints_[d.name] = {ref, j.where};
      const bool last = k + 1 == joints.size();
      if (last && anchor.isZero(0.0)) {
        d.child = name;
      } else {
        d.child = name + "@" + d.name;
        result_.description.links.push_back({d.child, {}, {}});
      }
      result_.description.joints.push_back(d);
      from = d.child;
      from_M_next = Pose{Matrix3::Identity(), -anchor};
      if (last && d.child != name) {
        JointDescription fixed;
        fixed.name = name + "@anchor";
        fixed.parent = d.child;
        fixed.child = name;
        fixed.origin = from_M_next;
        result_.description.joints.push_back(fixed);
      }
    }
  }

  JointLimits readLimits(const Resolved& j, bool hinge, double unit, JointType& type) const {
    JointLimits limits;
    const auto isLimited = [&](const char* flag, const char* range) {
      const char* v = j.get(flag);
      const std::string s = v ? v : "auto";
      if (s == "true") return true;
      if (s == "false") return false;
      if (s != "auto") throw Error(j.where + ": '" + flag + "' must be true, false or auto");
      return compiler_.autoLimits && j.get(range) != nullptr;
    };
    if (isLimited("limited", "range")) {
      const char* range = j.get("range");
      const std::vector<double> r =
          range ? numbers(range, 2, j.where, "range") : std::vector<double>{0.0, 0.0};
      if (r[0] > r[1]) throw Error(j.where + ": range has its lower end above its upper end");
      limits.lower = r[0] * unit;
      limits.upper = r[1] * unit;
      type = hinge ? JointType::Revolute : JointType::Prismatic;
    } else {
      type = hinge ? JointType::Continuous : JointType::Prismatic;
    }
    if (isLimited("actuatorfrclimited", "actuatorfrcrange")) {
      const char* range = j.get("actuatorfrcrange");
      if (range) {
        const std::vector<double> r = numbers(range, 2, j.where, "actuatorfrcrange");
        limits.effort = std::max(std::abs(r[0]), std::abs(r[1]));
      }
    }
    return limits;
  }

  Inertial readInertial(const tinyxml2::XMLElement* e) const {
    const Resolved r = plain(e);
    if (!e->Attribute("pos")) throw Error(r.where + ": needs pos");
    if (!e->Attribute("mass")) throw Error(r.where + ": needs mass");
    Inertial in;
    in.mass = r.number("mass", 0.0);
    if (in.mass < 0.0) throw Error(r.where + ": a negative mass");
    in.com = r.vector("pos", Vector3::Zero());
    const Matrix3 R = orientation(r, compiler_);
    Matrix3 I;
    if (const char* diag = e->Attribute("diaginertia")) {
      I = vector3(diag, r.where, "diaginertia").asDiagonal();
    } else if (const char* full = e->Attribute("fullinertia")) {
      if (!R.isIdentity(0.0))
        throw Error(r.where + ": fullinertia is in the body frame; it takes no orientation");
      const std::vector<double> f = numbers(full, 6, r.where, "fullinertia");
      I << f[0], f[3], f[4], f[3], f[1], f[5], f[4], f[5], f[2];
    } else {
      throw Error(r.where + ": needs diaginertia or fullinertia");
    }
    const Vector3 moments = Eigen::SelfAdjointEigenSolver<Matrix3>(I).eigenvalues();  // ascending
    if (moments[0] < 0.0 || moments[0] + moments[1] < moments[2] * (1.0 - 1e-12))
      throw Error(r.where + ": not the inertia of a body: its principal moments must be >= 0 " +
                  "and satisfy A + B >= C");
    in.inertia = R * I * R.transpose();
    return in;
  }

  /// The elements inside a body (or the world, or a frame in either): child bodies, frames,
  /// sites; geoms add mass to `geoms` when the body's inertia comes from them.
  void walkChildren(const tinyxml2::XMLElement* e, const std::string& link, const Pose& link_M_e,
                    int cls, Inertial* geoms) {
    const bool isBody = std::string(e->Name()) == "body";
    for (const auto* c = e->FirstChildElement(); c; c = c->NextSiblingElement()) {
      const std::string tag = c->Name();
      if (tag == "body") {
        addBody({c, link_M_e, cls}, link);
      } else if (tag == "frame") {
        walkChildren(c, link, link_M_e * pose(plain(c), compiler_), childClass(c, cls), geoms);
      } else if (tag == "site") {
        addSite(resolve(c, cls), link, link_M_e);
      } else if (tag == "geom") {
        const Resolved geom = resolve(c, cls);
        if (const auto shape = geomCollision(geom, link_M_e, compiler_))
          for (LinkDescription& l : result_.description.links)
            if (l.name == link) l.collisions.push_back(*shape);
        if (!geoms) continue;
        if (const auto g = geomInertial(geom, link_M_e, compiler_))
          *geoms = detail::mergeInertial(*geoms, *g, Pose::identity());
      } else if (tag == "joint" || tag == "freejoint" || tag == "inertial") {
        if (!isBody)
          throw Error(at(source_, c) + ": belongs in a <body>, not in <" + e->Name() + ">");
      } else if (tag != "camera" && tag != "light") {
        throw Error(at(source_, c) + ": unsupported element in <" + e->Name() + ">");
      }
    }
  }

  void addSite(const Resolved& site, const std::string& link, const Pose& link_M_parent) {
    const char* name = site.element->Attribute("name");
    if (!name) return;  // an unnamed site cannot be addressed
    for (const LinkDescription& l : result_.description.links)
      if (l.name == name)
        throw Error(site.where + ": site '" + name + "' has the name of a body or site");
    result_.description.links.push_back({name, {}, {}});
    JointDescription fixed;
    fixed.name = std::string(name) + "@site";
    fixed.parent = link;
    fixed.child = name;
    fixed.origin = link_M_parent * pose(site, compiler_);
    result_.description.joints.push_back(fixed);
  }

  /// <equality>: an active joint equality with a polynomial of degree ≤ 1 is a mimic joint
  /// (y − y₀ = c₀ + c₁ (x − x₀), y₀ and x₀ the joints' `ref`), or with no second joint, a joint
  /// locked at y₀ + c₀. Any other active equality closes a loop: an error.
  void readEquality(const tinyxml2::XMLElement* equality) {
    for (const auto* c = equality->FirstChildElement(); c; c = c->NextSiblingElement()) {
      Resolved r = resolve(c, 0);
      r.tag = "equality";
      const char* active = r.get("active");
      if (active && std::string(active) == "false") continue;
      const std::string tag = c->Name();
      if (tag != "joint")
        throw Error(r.where + ": equality constraints of this kind close a kinematic loop and " +
                    "are not supported (joint equalities are: mimic joints)");
      const char* joint1 = c->Attribute("joint1");
      if (!joint1) throw Error(r.where + ": needs joint1");
      const char* joint2 = c->Attribute("joint2");
      const char* poly = r.get("polycoef");
      std::vector<double> coef =
          poly ? numbers(poly, 5, r.where, "polycoef") : std::vector<double>{0, 1, 0, 0, 0};
      if (coef[2] != 0.0 || coef[3] != 0.0 || coef[4] != 0.0)
        throw Error(r.where + ": a polycoef of degree above 1 is not supported (mimic joints " +
                    "are linear)");
      JointDescription* y = findJoint(joint1, r.where);
      const double y0 = joints_.at(joint1).ref;
      if (!joint2) {
        y->limits.lower = y->limits.upper = y0 + coef[0];
        if (y->type == JointType::Continuous) y->type = JointType::Revolute;
        continue;
      }
      findJoint(joint2, r.where);
      const double x0 = joints_.at(joint2).ref;
      y->mimic.joint = joint2;
      y->mimic.multiplier = coef[1];
      y->mimic.offset = coef[0] + y0 - coef[1] * x0;
    }
  }

  JointDescription* findJoint(const std::string& name, const std::string& where) {
    for (JointDescription& j : result_.description.joints)
      if (j.name == name && j.type != JointType::Fixed) return &j;
    throw Error(where + ": no hinge or slide joint named '" + name + "'");
  }

  /// <compiler boundmass boundinertia settotalmass>, applied as MuJoCo does after the tree.
  void applyMassSettings() {
    std::vector<LinkDescription>& links = result_.description.links;
    for (LinkDescription& link : links) {
      if (!bodyLinks_.count(link.name)) continue;  // the world, sites and joint anchors
      Inertial& in = link.inertial;
      if (compiler_.boundMass > 0.0 && in.mass < compiler_.boundMass) in.mass = compiler_.boundMass;
      if (compiler_.boundInertia > 0.0) {
        const Eigen::SelfAdjointEigenSolver<Matrix3> eig(in.inertia);
        const Vector3 moments = eig.eigenvalues().cwiseMax(compiler_.boundInertia);
        in.inertia = eig.eigenvectors() * moments.asDiagonal() * eig.eigenvectors().transpose();
      }
    }
    if (compiler_.totalMass > 0.0) {
      double total = 0.0;
      for (const LinkDescription& l : links) total += l.inertial.mass;
      if (!(total > 0.0)) throw Error(source_ + ": settotalmass on a model without mass");
      const double scale = compiler_.totalMass / total;
      for (LinkDescription& l : links) {
        l.inertial.mass *= scale;
        l.inertial.inertia *= scale;
      }
    }
  }

  struct JointRecord {
    double ref = 0.0;
    std::string where;
  };

  std::string source_;
  Compiler compiler_;
  Defaults defaults_;
  MjcfDescription result_;
  std::map<const tinyxml2::XMLElement*, int> bodyIds_;
  std::set<std::string> bodyLinks_;  // links that are MuJoCo bodies
  std::map<std::string, JointRecord> joints_;
};

}  // namespace detail::mjcf

/// Parses MJCF text. `source` names the text in error messages; `directory` is where its
/// <include> files are (the main file's directory; empty: text that includes nothing).
inline MjcfDescription mjcfDescriptionFromString(const std::string& xml,
                                                 const std::string& source = "<mjcf string>",
                                                 const std::filesystem::path& directory = {}) {
  tinyxml2::XMLDocument doc;
  if (doc.Parse(xml.c_str(), xml.size()) != tinyxml2::XML_SUCCESS)
    throw Error(source + ":" + std::to_string(doc.ErrorLineNum()) +
                ": not a valid MJCF: malformed XML (" + doc.ErrorName() + ")");
  tinyxml2::XMLElement* root = doc.RootElement();
  if (!root || std::string(root->Name()) != "mujoco")
    throw Error(source + ": not an MJCF file: the root element is not <mujoco>");
  detail::mjcf::Origins origins;
  std::set<std::string> included;
  detail::mjcf::expandIncludes(doc, root, directory, source, origins, included);
  detail::mjcf::mergeWorldbodies(root, source);
  // The reader's messages name an included element's own file and line.
  struct Scope {
    const detail::mjcf::Origins* saved = detail::mjcf::includedOrigins;
    ~Scope() { detail::mjcf::includedOrigins = saved; }
  } scope;
  detail::mjcf::includedOrigins = origins.empty() ? nullptr : &origins;
  return detail::mjcf::Reader(source).read(root);
}

inline MjcfDescription mjcfDescriptionFromFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw Error(path + ": cannot open MJCF file");
  std::ostringstream text;
  text << in.rdbuf();
  return mjcfDescriptionFromString(text.str(), path, std::filesystem::path(path).parent_path());
}

/// Loads an MJCF file as a Model with the base its file implies: floating when its top-level
/// body has a free joint, else fixed.
inline Model loadMjcf(const std::string& path) {
  const MjcfDescription d = mjcfDescriptionFromFile(path);
  return buildModel(d.description, d.base);
}

/// As loadMjcf, with the base chosen by the caller (a floating robot bolted down, say).
inline Model loadMjcf(const std::string& path, Base base) {
  return buildModel(mjcfDescriptionFromFile(path).description, base);
}

}  // namespace retarget
