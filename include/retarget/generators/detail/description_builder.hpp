#pragma once
// Small helpers the model generators share to write links and joints tersely.

#include <string>

#include "retarget/model/description.hpp"

namespace retarget::detail {

/// Inertial of a solid box of size (x, y, z) whose centre is at `com` in the link frame.
inline Inertial boxInertial(double mass, const Vector3& size, const Vector3& com) {
  Inertial in;
  in.mass = mass;
  in.com = com;
  const Vector3 s2 = size.cwiseProduct(size);
  in.inertia =
      (mass / 12.0 * Vector3(s2.y() + s2.z(), s2.x() + s2.z(), s2.x() + s2.y())).asDiagonal();
  return in;
}

class DescriptionBuilder {
 public:
  explicit DescriptionBuilder(ModelDescription& d) : d_(d) {}

  void link(const std::string& name, const Inertial& inertial = {}) {
    d_.links.push_back({name, inertial, {}});
  }
  void revolute(const std::string& name, const std::string& parent, const std::string& child,
                const Pose& origin, const Vector3& axis, double lower, double upper,
                double velocity, double effort) {
    JointDescription j;
    j.name = name;
    j.type = JointType::Revolute;
    j.parent = parent;
    j.child = child;
    j.origin = origin;
    j.axis = axis;
    j.limits = {lower, upper, velocity, effort};
    d_.joints.push_back(j);
  }
  void fixed(const std::string& name, const std::string& parent, const std::string& child,
             const Pose& origin) {
    JointDescription j;
    j.name = name;
    j.type = JointType::Fixed;
    j.parent = parent;
    j.child = child;
    j.origin = origin;
    d_.joints.push_back(j);
  }

 private:
  ModelDescription& d_;
};

inline Pose translation(double x, double y, double z) {
  return {Matrix3::Identity(), Vector3(x, y, z)};
}

}  // namespace retarget::detail
