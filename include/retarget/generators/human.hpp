#pragma once
// The project's own human model, in the Xsens MVN style: the 23 MVN segments (Pelvis, L5, L3,
// T12, T8, Neck, Head, Right/Left Shoulder, UpperArm, ForeArm, Hand, UpperLeg, LowerLeg, Foot,
// Toe), each of the 22 spherical joints written as three revolute joints <joint>_rotx, _roty,
// _rotz through massless links <segment>_f1, _f2 (66 DoF, joint names as in MVNX v3).
//
// The zero posture is the N-pose (standing, arms along the body) with every segment frame
// parallel to the world: x forward, y left, z up, as MVN defines its segment frames at
// calibration. Segment lengths are fractions of the height and masses fractions of the body
// mass, from Winter, "Biomechanics and Motor Control of Human Movement" (anthropometric
// table); joint limits are generous anatomical ranges of motion, not placeholders.

#include <array>
#include <string>

#include "retarget/generators/detail/description_builder.hpp"

namespace retarget {

struct HumanParameters {
  double height = 1.75;  // m
  double mass = 70.0;    // kg
  std::string name = "retarget_human";
};

namespace detail {

/// Range of motion of one spherical joint about its x, y, z axes (right side; rad).
struct RangeOfMotion {
  std::array<double, 3> lower, upper;
};

}  // namespace detail

inline ModelDescription humanDescription(const HumanParameters& p = {}) {
  using detail::translation;
  const double h = p.height, m = p.mass;
  ModelDescription d;
  d.name = p.name;
  d.source = "<generated human>";
  detail::DescriptionBuilder build(d);

  // A segment box: width w and depth t (fractions of h), length l, hanging down (sign −1) or
  // standing up (+1) from the segment origin.
  const auto segment = [&](const std::string& name, double massFraction, double w, double t,
                           double length, double sign) {
    build.link(name, detail::boxInertial(massFraction * m, Vector3(t * h, w * h, length),
                                         Vector3(0, 0, sign * length / 2)));
  };
  // One spherical joint as rotx → roty → rotz; `mirror` flips the x and z ranges for the left
  // side, whose abduction and axial rotation have the opposite sign about the same axes.
  const auto spherical = [&](const std::string& joint, const std::string& parent,
                             const std::string& child, const Pose& origin,
                             const detail::RangeOfMotion& rom, bool mirror) {
    const std::array<std::string, 3> axisName = {"x", "y", "z"};
    std::string from = parent;
    for (int k = 0; k < 3; ++k) {
      const std::string to = k < 2 ? child + "_f" + std::to_string(k + 1) : child;
      if (k < 2) build.link(to);
      double lo = rom.lower[k], hi = rom.upper[k];
      if (mirror && k != 1) {
        const double mirroredUpper = -lo;
        lo = -hi;
        hi = mirroredUpper;
      }
      build.revolute(joint + "_rot" + axisName[k], from, to, k == 0 ? origin : Pose::identity(),
                     Vector3::Unit(k), lo, hi, 15.0, 200.0);
      from = to;
    }
  };

  // Heights above the ground in the N-pose (fractions of h).
  const double hipZ = 0.530, kneeZ = 0.285, ankleZ = 0.039, shoulderZ = 0.818;
  const double l5s1Z = 0.560, l4l3Z = 0.605, l1t12Z = 0.650, t9t8Z = 0.710, t1c7Z = 0.840,
               c1HeadZ = 0.900, clavicleZ = 0.825;
  const double hipY = 0.052, clavicleY = 0.020, shoulderY = 0.129;
  const double upperArm = 0.186, foreArm = 0.146, hand = 0.108, footForward = 0.110;

  // Ranges of motion (rad) for the right side; the left side mirrors x and z.
  const detail::RangeOfMotion spine{{-0.4, -0.4, -0.5}, {0.4, 0.8, 0.5}};
  const detail::RangeOfMotion neck{{-0.6, -0.8, -1.2}, {0.6, 0.9, 1.2}};
  const detail::RangeOfMotion head{{-0.5, -0.6, -0.8}, {0.5, 0.6, 0.8}};
  const detail::RangeOfMotion clavicle{{-0.5, -0.4, -0.5}, {0.5, 0.4, 0.5}};
  const detail::RangeOfMotion shoulder{{-3.1, -3.1, -1.6}, {0.8, 1.0, 1.6}};
  const detail::RangeOfMotion elbow{{-0.2, -2.6, -1.6}, {0.2, 0.05, 1.6}};
  const detail::RangeOfMotion wrist{{-0.6, -1.2, -0.5}, {0.6, 1.2, 0.5}};
  const detail::RangeOfMotion hip{{-0.8, -2.1, -0.8}, {0.5, 0.5, 0.8}};
  const detail::RangeOfMotion knee{{-0.2, -0.05, -0.6}, {0.2, 2.4, 0.6}};
  const detail::RangeOfMotion ankle{{-0.6, -0.9, -0.6}, {0.6, 0.9, 0.6}};
  const detail::RangeOfMotion ballFoot{{-0.2, -0.9, -0.2}, {0.2, 0.5, 0.2}};

  // Trunk: mass fractions sum with the limbs to 1.
  segment("Pelvis", 0.142, 0.19, 0.12, (l5s1Z - hipZ) * h + 0.05 * h, 1);
  segment("L5", 0.050, 0.18, 0.11, (l4l3Z - l5s1Z) * h, 1);
  segment("L3", 0.050, 0.18, 0.11, (l1t12Z - l4l3Z) * h, 1);
  segment("T12", 0.050, 0.19, 0.12, (t9t8Z - l1t12Z) * h, 1);
  segment("T8", 0.185, 0.22, 0.13, (t1c7Z - t9t8Z) * h, 1);
  segment("Neck", 0.012, 0.06, 0.06, (c1HeadZ - t1c7Z) * h, 1);
  segment("Head", 0.069, 0.09, 0.11, (1.0 - c1HeadZ) * h, 1);
  spherical("jL5S1", "Pelvis", "L5", translation(0, 0, (l5s1Z - hipZ) * h), spine, false);
  spherical("jL4L3", "L5", "L3", translation(0, 0, (l4l3Z - l5s1Z) * h), spine, false);
  spherical("jL1T12", "L3", "T12", translation(0, 0, (l1t12Z - l4l3Z) * h), spine, false);
  spherical("jT9T8", "T12", "T8", translation(0, 0, (t9t8Z - l1t12Z) * h), spine, false);
  spherical("jT1C7", "T8", "Neck", translation(0, 0, (t1c7Z - t9t8Z) * h), neck, false);
  spherical("jC1Head", "Neck", "Head", translation(0, 0, (c1HeadZ - t1c7Z) * h), head, false);

  for (const bool left : {false, true}) {
    const std::string side = left ? "Left" : "Right";
    const double y = left ? 1.0 : -1.0;
    // The clavicle segment points sideways; the limbs hang down.
    build.link(
        side + "Shoulder",
        detail::boxInertial(0.010 * m, Vector3(0.04 * h, (shoulderY - clavicleY) * h, 0.04 * h),
                            Vector3(0, y * (shoulderY - clavicleY) * h / 2, 0)));
    segment(side + "UpperArm", 0.028, 0.05, 0.05, upperArm * h, -1);
    segment(side + "ForeArm", 0.016, 0.04, 0.04, foreArm * h, -1);
    segment(side + "Hand", 0.006, 0.05, 0.02, hand * h, -1);
    segment(side + "UpperLeg", 0.100, 0.08, 0.08, (hipZ - kneeZ) * h, -1);
    segment(side + "LowerLeg", 0.0465, 0.06, 0.06, (kneeZ - ankleZ) * h, -1);
    build.link(side + "Foot",
               detail::boxInertial(0.0115 * m, Vector3(footForward * h, 0.055 * h, ankleZ * h),
                                   Vector3(footForward * h / 2 - 0.02 * h, 0, -ankleZ * h / 2)));
    build.link(side + "Toe", detail::boxInertial(0.003 * m, Vector3(0.04 * h, 0.055 * h, 0.02 * h),
                                                 Vector3(0.02 * h, 0, 0.01 * h)));

    spherical("j" + side + "C7Shoulder", "T8", side + "Shoulder",
              translation(0, y * clavicleY * h, (clavicleZ - t9t8Z) * h), clavicle, left);
    spherical("j" + side + "Shoulder", side + "Shoulder", side + "UpperArm",
              translation(0, y * (shoulderY - clavicleY) * h, (shoulderZ - clavicleZ) * h),
              shoulder, left);
    spherical("j" + side + "Elbow", side + "UpperArm", side + "ForeArm",
              translation(0, 0, -upperArm * h), elbow, left);
    spherical("j" + side + "Wrist", side + "ForeArm", side + "Hand",
              translation(0, 0, -foreArm * h), wrist, left);
    spherical("j" + side + "Hip", "Pelvis", side + "UpperLeg", translation(0, y * hipY * h, 0), hip,
              left);
    spherical("j" + side + "Knee", side + "UpperLeg", side + "LowerLeg",
              translation(0, 0, -(hipZ - kneeZ) * h), knee, left);
    spherical("j" + side + "Ankle", side + "LowerLeg", side + "Foot",
              translation(0, 0, -(kneeZ - ankleZ) * h), ankle, left);
    spherical("j" + side + "BallFoot", side + "Foot", side + "Toe",
              translation(footForward * h, 0, -ankleZ * h + 0.01 * h), ballFoot, left);
  }
  return d;
}

}  // namespace retarget
