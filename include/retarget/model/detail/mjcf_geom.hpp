#pragma once
// Geoms in the MJCF reader (mjcf.hpp): a geom's pose and size (fromto included), and the mass
// properties of primitive geoms, which MuJoCo infers for a body without an <inertial> (with
// inertiafromgeom="auto", its default) or for every body (inertiafromgeom="true"). The
// formulas are those of a uniform solid of the geom's shape; a mesh would need its file, so a
// mesh geom that carries mass is an error naming it.

#include <cmath>
#include <optional>
#include <string>
#include <vector>

#include "retarget/model/description.hpp"
#include "retarget/model/detail/mjcf_attributes.hpp"

namespace retarget::detail::mjcf {

enum class GeomType { Plane, Hfield, Sphere, Capsule, Ellipsoid, Cylinder, Box, Mesh, Sdf };

inline GeomType geomType(const Resolved& g) {
  const char* t = g.get("type");
  const std::string s = t ? t : "sphere";
  if (s == "plane") return GeomType::Plane;
  if (s == "hfield") return GeomType::Hfield;
  if (s == "sphere") return GeomType::Sphere;
  if (s == "capsule") return GeomType::Capsule;
  if (s == "ellipsoid") return GeomType::Ellipsoid;
  if (s == "cylinder") return GeomType::Cylinder;
  if (s == "box") return GeomType::Box;
  if (s == "mesh") return GeomType::Mesh;
  if (s == "sdf") return GeomType::Sdf;
  throw Error(g.where + ": unknown geom type '" + s + "'");
}

/// A primitive geom as placed in its body: pose, and size as MJCF writes it (radius, half
/// lengths), with fromto resolved.
struct Geom {
  GeomType type = GeomType::Sphere;
  Pose body_M_geom;
  Vector3 size = Vector3::Zero();
};

inline Geom readGeom(const Resolved& g, const Pose& body_M_parent, const Compiler& compiler) {
  Geom out;
  out.type = geomType(g);
  const char* sizeText = g.get("size");
  const std::vector<double> size =
      sizeText ? numbers(sizeText, -1, g.where, "size") : std::vector<double>{};
  for (std::size_t i = 0; i < size.size() && i < 3; ++i) out.size[static_cast<int>(i)] = size[i];
  Pose local;
  if (const char* fromto = g.get("fromto")) {
    if (out.type != GeomType::Capsule && out.type != GeomType::Cylinder &&
        out.type != GeomType::Box && out.type != GeomType::Ellipsoid)
      throw Error(g.where + ": fromto is only for capsule, cylinder, box and ellipsoid geoms");
    const std::vector<double> f = numbers(fromto, 6, g.where, "fromto");
    const Vector3 a(f[0], f[1], f[2]), b(f[3], f[4], f[5]);
    local.p = 0.5 * (a + b);
    local.R = rotationFromZ(b - a, g.where + " (fromto)");
    const double half = 0.5 * (b - a).norm();
    const bool round = out.type == GeomType::Capsule || out.type == GeomType::Cylinder;
    out.size[round ? 1 : 2] = half;
  } else {
    local = pose(g, compiler);
  }
  // How many sizes each shape needs (fromto supplies the length).
  const std::size_t needed = [&]() -> std::size_t {
    switch (out.type) {
      case GeomType::Sphere:
        return 1;
      case GeomType::Capsule:
      case GeomType::Cylinder:
        return g.get("fromto") ? 1 : 2;
      case GeomType::Box:
      case GeomType::Ellipsoid:
        return g.get("fromto") ? 2 : 3;
      default:
        return 0;
    }
  }();
  if (size.size() < needed)
    throw Error(g.where + ": needs " + std::to_string(needed) + " size values, got " +
                std::to_string(size.size()));
  out.body_M_geom = body_M_parent * local;
  return out;
}

/// Volume and inertia about the centre, in the geom frame, per unit mass (the inertia) of a
/// uniform solid; nullopt for a shape without volume (plane, height field).
struct UnitMassProperties {
  double volume;
  Vector3 inertiaPerMass;  // principal moments divided by the mass
};

inline std::optional<UnitMassProperties> unitMassProperties(const Geom& g) {
  const double r = g.size[0];
  switch (g.type) {
    case GeomType::Sphere:
      return UnitMassProperties{4.0 / 3.0 * M_PI * r * r * r, Vector3::Constant(0.4 * r * r)};
    case GeomType::Ellipsoid: {
      const Vector3 s = g.size;
      return UnitMassProperties{
          4.0 / 3.0 * M_PI * s[0] * s[1] * s[2],
          Vector3(s[1] * s[1] + s[2] * s[2], s[0] * s[0] + s[2] * s[2], s[0] * s[0] + s[1] * s[1]) /
              5.0};
    }
    case GeomType::Cylinder: {
      const double h = 2.0 * g.size[1];
      const double axial = (3.0 * r * r + h * h) / 12.0;
      return UnitMassProperties{M_PI * r * r * h, Vector3(axial, axial, 0.5 * r * r)};
    }
    case GeomType::Capsule: {
      // A cylinder of length h and two hemispheres; each hemisphere's inertia about the capsule's
      // centre by the parallel-axis theorem from its own centre of mass, 3r/8 from the cap's base.
      const double h = 2.0 * g.size[1];
      const double cylinder = M_PI * r * r * h, sphere = 4.0 / 3.0 * M_PI * r * r * r;
      const double volume = cylinder + sphere;
      const double cw = cylinder / volume, sw = sphere / volume;  // mass fractions
      double axial = cw * (3.0 * r * r + h * h) / 12.0;
      axial += sw * (0.4 * r * r + h * (3.0 * r + 2.0 * h) / 8.0);
      return UnitMassProperties{volume, Vector3(axial, axial, cw * 0.5 * r * r + sw * 0.4 * r * r)};
    }
    case GeomType::Box: {
      const Vector3 s = 2.0 * g.size;
      return UnitMassProperties{
          s[0] * s[1] * s[2],
          Vector3(s[1] * s[1] + s[2] * s[2], s[0] * s[0] + s[2] * s[2], s[0] * s[0] + s[1] * s[1]) /
              12.0};
    }
    default:
      return std::nullopt;
  }
}

/// The mass properties a geom adds to its body (in the body frame), or nullopt when it adds
/// none: a group outside inertiagrouprange, a visual geom discarded, zero mass or density, a
/// shape without volume.
inline std::optional<Inertial> geomInertial(const Resolved& g, const Pose& body_M_parent,
                                            const Compiler& compiler) {
  const int group = integer(g.number("group", 0), g.where, "group");
  if (group < compiler.groupLow || group > compiler.groupHigh) return std::nullopt;
  if (compiler.discardVisual && g.number("contype", 1) == 0 && g.number("conaffinity", 1) == 0)
    return std::nullopt;
  const char* massText = g.get("mass");
  const double density = g.number("density", 1000.0);
  if (massText ? numbers(massText, 1, g.where, "mass")[0] == 0.0 : density == 0.0)
    return std::nullopt;
  const GeomType type = geomType(g);
  if (type == GeomType::Mesh || type == GeomType::Sdf)
    throw Error(g.where + ": a mesh geom carries mass, and its inertia needs the mesh itself; " +
                "give its body an <inertial>, or the geom mass=\"0\"");
  if (g.get("shellinertia") && std::string(g.get("shellinertia")) == "true")
    throw Error(g.where + ": shellinertia='true' is not supported");
  const Geom geom = readGeom(g, body_M_parent, compiler);
  const std::optional<UnitMassProperties> unit = unitMassProperties(geom);
  if (!unit) return std::nullopt;
  Inertial in;
  in.mass = massText ? numbers(massText, 1, g.where, "mass")[0] : density * unit->volume;
  if (!(in.mass >= 0.0)) throw Error(g.where + ": a negative mass");
  in.com = geom.body_M_geom.p;
  const Matrix3& R = geom.body_M_geom.R;
  in.inertia = R * (in.mass * unit->inertiaPerMass).asDiagonal() * R.transpose();
  return in;
}

/// The collision shape a geom gives its body (in the body frame), or nullopt: a geom that
/// collides with nothing (contype and conaffinity 0: a visual one), a mesh, a plane or a height
/// field, or one whose size cannot be read (an error only where its mass is needed).
inline std::optional<CollisionShape> geomCollision(const Resolved& g, const Pose& body_M_parent,
                                                   const Compiler& compiler) {
  if (g.number("contype", 1) == 0 && g.number("conaffinity", 1) == 0) return std::nullopt;
  CollisionShape shape;
  switch (geomType(g)) {
    case GeomType::Box:
      shape.type = CollisionShape::Type::Box;
      break;
    case GeomType::Sphere:
      shape.type = CollisionShape::Type::Sphere;
      break;
    case GeomType::Cylinder:
      shape.type = CollisionShape::Type::Cylinder;
      break;
    case GeomType::Capsule:
      shape.type = CollisionShape::Type::Capsule;
      break;
    default:
      return std::nullopt;
  }
  try {
    const Geom geom = readGeom(g, body_M_parent, compiler);
    shape.link_M_shape = geom.body_M_geom;
    shape.size = geom.size;
  } catch (const Error&) {
    return std::nullopt;
  }
  return shape;
}

}  // namespace retarget::detail::mjcf
