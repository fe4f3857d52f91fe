#pragma once
// The attribute layer of the MJCF reader (mjcf.hpp): numbers, the <compiler> settings that change
// what a number means (angle units, Euler sequence), the five ways MJCF writes an orientation,
// and default classes (an element's attribute comes from the element, else from its class, else
// from that class's ancestors up to "main"). Every error names the file and the line.

#include <tinyxml2.h>

#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <map>
#include <string>
#include <vector>

#include "retarget/core/error.hpp"
#include "retarget/model/pose.hpp"

namespace retarget::detail::mjcf {

/// Where an element that an <include> brought in was written (mjcf_include.hpp).
struct Origin {
  std::string file;
  int line = 0;
};
using Origins = std::map<const tinyxml2::XMLElement*, Origin>;
/// The included elements of the model being read on this thread (null: none).
inline thread_local const Origins* includedOrigins = nullptr;

/// "file:line: <tag>" for messages: the main file's, or the included file's for an element an
/// <include> brought in.
inline std::string at(const std::string& source, const tinyxml2::XMLElement* e) {
  if (includedOrigins)
    if (const auto it = includedOrigins->find(e); it != includedOrigins->end())
      return it->second.file + ":" + std::to_string(it->second.line) + ": <" + e->Name() + ">";
  return source + ":" + std::to_string(e->GetLineNum()) + ": <" + e->Name() + ">";
}

/// The <compiler> settings the kinematics and mass properties depend on.
struct Compiler {
  bool degrees = true;  // angle="degree" is MJCF's default
  std::string eulerSequence = "xyz";
  bool autoLimits = true;  // a range given makes a joint limited (MuJoCo ≥ 2.3.0)
  enum class InertiaFromGeom { False, True, Auto } inertiaFromGeom = InertiaFromGeom::Auto;
  int groupLow = 0, groupHigh = 5;  // inertiagrouprange
  bool discardVisual = false;
  double boundMass = 0.0, boundInertia = 0.0;
  double totalMass = -1.0;  // settotalmass; negative: not set
};

/// Parses exactly `count` numbers (or, with count < 0, any number of them) from a value.
inline std::vector<double> numbers(const char* text, int count, const std::string& where,
                                   const char* attribute) {
  std::vector<double> out;
  const char* s = text;
  for (;;) {
    while (*s && std::isspace(static_cast<unsigned char>(*s))) ++s;
    if (!*s) break;
    char* end = nullptr;
    errno = 0;
    const double v = std::strtod(s, &end);
    if (end == s || errno == ERANGE || !std::isfinite(v))
      throw Error(where + ": attribute '" + attribute + "' is not a list of finite numbers: '" +
                  text + "'");
    out.push_back(v);
    s = end;
  }
  if (count >= 0 && static_cast<int>(out.size()) != count)
    throw Error(where + ": attribute '" + attribute + "' needs " + std::to_string(count) +
                " numbers, got " + std::to_string(out.size()) + ": '" + text + "'");
  return out;
}

/// A whole number (a geom group, a group range's ends).
inline int integer(double v, const std::string& where, const char* attribute) {
  if (!(std::abs(v) <= 1e9) || v != std::floor(v))
    throw Error(where + ": attribute '" + attribute + "' must be a whole number");
  return static_cast<int>(v);
}

inline Vector3 vector3(const char* text, const std::string& where, const char* attribute) {
  const std::vector<double> v = numbers(text, 3, where, attribute);
  return {v[0], v[1], v[2]};
}

/// The rotation that takes +z onto `z` by the shortest arc (MJCF's `zaxis`, a geom's `fromto`);
/// a half turn about x when z points down.
inline Matrix3 rotationFromZ(const Vector3& z, const std::string& where) {
  const double n = z.norm();
  if (!(n > 1e-14)) throw Error(where + ": a zero-length axis gives no orientation");
  const Vector3 to = z / n;
  const Vector3 cross = Vector3::UnitZ().cross(to);
  const double s = cross.norm(), c = to.z();
  if (s < 1e-14)
    return c > 0 ? Matrix3::Identity() : Matrix3(Eigen::AngleAxisd(M_PI, Vector3::UnitX()));
  return Eigen::AngleAxisd(std::atan2(s, c), cross / s).toRotationMatrix();
}

/// A default class: the <joint>, <geom> and <site> elements of one <default class="…">.
struct DefaultClass {
  std::string name;
  int parent = -1;
  std::map<std::string, const tinyxml2::XMLElement*> elements;  // tag → its default element
};

class Defaults {
 public:
  Defaults() { classes_.push_back({"main", -1, {}}); }

  /// Reads a top-level <default> (the "main" class) and the classes nested in it.
  void read(const tinyxml2::XMLElement* element, const std::string& source) {
    read(element, 0, source);
  }

  /// The class an element names, by name; an unknown name is an error at the element.
  int find(const char* name, const std::string& where) const {
    const auto it = byName_.find(name);
    if (it == byName_.end())
      throw Error(where + ": class '" + std::string(name) + "' is not defined in <default>");
    return it->second;
  }

  /// The value of `attribute` for an element of `tag` in class `cls`: the nearest class up the
  /// chain that sets it, or null.
  const char* value(int cls, const std::string& tag, const char* attribute) const {
    for (int c = cls; c >= 0; c = classes_[c].parent) {
      const auto it = classes_[c].elements.find(tag);
      if (it == classes_[c].elements.end()) continue;
      if (const char* v = it->second->Attribute(attribute)) return v;
    }
    return nullptr;
  }

 private:
  void read(const tinyxml2::XMLElement* element, int cls, const std::string& source) {
    for (const auto* e = element->FirstChildElement(); e; e = e->NextSiblingElement()) {
      const std::string tag = e->Name();
      if (tag == "default") {
        const char* name = e->Attribute("class");
        if (!name) throw Error(at(source, e) + ": a nested default needs a class name");
        if (byName_.count(name))
          throw Error(at(source, e) + ": class '" + name + "' is defined twice");
        byName_[name] = static_cast<int>(classes_.size());
        classes_.push_back({name, cls, {}});
        read(e, byName_[name], source);
      } else {
        classes_[cls].elements[tag] = e;  // only joint, geom and site defaults are looked up
      }
    }
  }

  std::vector<DefaultClass> classes_;
  std::map<std::string, int> byName_{{"main", 0}};
};

/// An element of the tree with its default class resolved: `get` reads the element's own
/// attribute, else its class chain's.
struct Resolved {
  const tinyxml2::XMLElement* element;
  int cls = 0;
  const Defaults* defaults = nullptr;  // null: an element without defaults (body, frame)
  std::string where;
  const char* tag = nullptr;  // the defaults' tag when it is not the element's (<equality>)

  const char* get(const char* attribute) const {
    if (const char* v = element->Attribute(attribute)) return v;
    return defaults ? defaults->value(cls, tag ? tag : element->Name(), attribute) : nullptr;
  }
  double number(const char* attribute, double fallback) const {
    const char* v = get(attribute);
    return v ? numbers(v, 1, where, attribute)[0] : fallback;
  }
  Vector3 vector(const char* attribute, const Vector3& fallback) const {
    const char* v = get(attribute);
    return v ? vector3(v, where, attribute) : fallback;
  }
};

/// The orientation an element writes with quat, axisangle, euler, xyaxes or zaxis (at most one
/// of them), read from the element itself, else from its class. Identity when none is given.
inline Matrix3 orientation(const Resolved& r, const Compiler& compiler) {
  static const char* const kinds[] = {"quat", "axisangle", "euler", "xyaxes", "zaxis"};
  const tinyxml2::XMLElement* from = nullptr;
  for (const char* kind : kinds)
    if (r.element->Attribute(kind)) from = r.element;
  const auto read = [&](const char* kind) -> const char* {
    return from ? from->Attribute(kind) : r.get(kind);
  };
  int given = 0;
  for (const char* kind : kinds) given += read(kind) != nullptr;
  if (given == 0) return Matrix3::Identity();
  if (given > 1)
    throw Error(r.where + ": more than one of quat, axisangle, euler, xyaxes, zaxis is given");
  const double unit = compiler.degrees ? M_PI / 180.0 : 1.0;
  if (const char* v = read("quat")) {
    const std::vector<double> q = numbers(v, 4, r.where, "quat");
    const Quaternion quat(q[0], q[1], q[2], q[3]);
    if (!(quat.norm() > 1e-14)) throw Error(r.where + ": attribute 'quat' is zero");
    return quat.normalized().toRotationMatrix();
  }
  if (const char* v = read("axisangle")) {
    const std::vector<double> a = numbers(v, 4, r.where, "axisangle");
    const Vector3 axis(a[0], a[1], a[2]);
    if (!(axis.norm() > 1e-14)) throw Error(r.where + ": attribute 'axisangle' has a zero axis");
    return Eigen::AngleAxisd(a[3] * unit, axis.normalized()).toRotationMatrix();
  }
  if (const char* v = read("euler")) {
    const Vector3 e = vector3(v, r.where, "euler");
    const std::string& seq = compiler.eulerSequence;
    Matrix3 R = Matrix3::Identity();
    for (int i = 0; i < 3; ++i) {
      const char c = seq[i];
      const int k = std::tolower(c) - 'x';
      const Matrix3 Ri = Eigen::AngleAxisd(e[i] * unit, Vector3::Unit(k)).toRotationMatrix();
      // Lower case: about the axes as they have moved (intrinsic); upper case: fixed axes.
      R = std::islower(static_cast<unsigned char>(c)) ? Matrix3(R * Ri) : Matrix3(Ri * R);
    }
    return R;
  }
  if (const char* v = read("xyaxes")) {
    const std::vector<double> a = numbers(v, 6, r.where, "xyaxes");
    Vector3 x(a[0], a[1], a[2]), y(a[3], a[4], a[5]);
    if (!(x.norm() > 1e-14)) throw Error(r.where + ": attribute 'xyaxes' has a zero x axis");
    x.normalize();
    y -= x * x.dot(y);
    if (!(y.norm() > 1e-14))
      throw Error(r.where + ": attribute 'xyaxes' has a y axis parallel to its x axis");
    y.normalize();
    Matrix3 R;
    R << x, y, x.cross(y);
    return R;
  }
  return rotationFromZ(vector3(read("zaxis"), r.where, "zaxis"), r.where);
}

/// An element's pose in its parent frame: `pos` and the orientation.
inline Pose pose(const Resolved& r, const Compiler& compiler) {
  return {orientation(r, compiler), r.vector("pos", Vector3::Zero())};
}

/// Reads <compiler>; attributes that would change the kinematics or the masses in a way this
/// reader does not reproduce are errors.
inline void readCompiler(const tinyxml2::XMLElement* e, const std::string& source, Compiler& c) {
  const std::string where = at(source, e);
  const auto flag = [&](const char* name, bool fallback) {
    const char* v = e->Attribute(name);
    if (!v) return fallback;
    const std::string s = v;
    if (s == "true") return true;
    if (s == "false") return false;
    throw Error(where + ": attribute '" + name + "' must be true or false, got '" + s + "'");
  };
  if (const char* angle = e->Attribute("angle")) {
    const std::string a = angle;
    if (a != "degree" && a != "radian")
      throw Error(where + ": attribute 'angle' must be degree or radian, got '" + a + "'");
    c.degrees = a == "degree";
  }
  if (const char* seq = e->Attribute("eulerseq")) {
    const std::string s = seq;
    bool ok = s.size() == 3;
    for (const char ch : s) ok = ok && std::string("xyzXYZ").find(ch) != std::string::npos;
    if (!ok) throw Error(where + ": attribute 'eulerseq' must be three of xyzXYZ, got '" + s + "'");
    c.eulerSequence = s;
  }
  if (const char* coordinate = e->Attribute("coordinate");
      coordinate && std::string(coordinate) != "local")
    throw Error(where + ": coordinate='" + coordinate +
                "' is not supported (only local coordinates, MuJoCo's only choice since 2.3.3)");
  if (const char* v = e->Attribute("inertiafromgeom")) {
    const std::string s = v;
    if (s == "true")
      c.inertiaFromGeom = Compiler::InertiaFromGeom::True;
    else if (s == "false")
      c.inertiaFromGeom = Compiler::InertiaFromGeom::False;
    else if (s == "auto")
      c.inertiaFromGeom = Compiler::InertiaFromGeom::Auto;
    else
      throw Error(where + ": attribute 'inertiafromgeom' must be true, false or auto, got '" + s +
                  "'");
  }
  if (const char* v = e->Attribute("inertiagrouprange")) {
    const std::vector<double> g = numbers(v, 2, where, "inertiagrouprange");
    c.groupLow = integer(g[0], where, "inertiagrouprange");
    c.groupHigh = integer(g[1], where, "inertiagrouprange");
  }
  c.autoLimits = flag("autolimits", c.autoLimits);
  c.discardVisual = flag("discardvisual", c.discardVisual);
  if (const char* v = e->Attribute("boundmass")) c.boundMass = numbers(v, 1, where, "boundmass")[0];
  if (const char* v = e->Attribute("boundinertia"))
    c.boundInertia = numbers(v, 1, where, "boundinertia")[0];
  if (const char* v = e->Attribute("settotalmass"))
    c.totalMass = numbers(v, 1, where, "settotalmass")[0];
  if (flag("balanceinertia", false))
    throw Error(where + ": balanceinertia='true' is not supported (it changes the inertias)");
  if (flag("alignfree", false))
    throw Error(where + ": alignfree='true' is not supported (it moves the floating body's frame)");
}

}  // namespace retarget::detail::mjcf
