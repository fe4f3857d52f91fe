#pragma once
// The project's own humanoid robot: an iCub-like layout with 32 revolute joints (torso 3,
// neck 3, arms 2 × 7, legs 2 × 6; 30 with pitch-only ankles), massless frames on the soles, hands
// and head (IMU), link names in the iCub style so that the shipped mapping reads like a real one.
//
// Axes are chosen so that a positive angle is the same anatomical motion on both sides
// (flexion, abduction, internal rotation); the mirrored side then has negative axes, as real
// URDFs do. The shoulders are tilted and the hips toed out through rotated joint origins, and
// the IMU frame is rotated, so that the model exercises every transform the loaders handle.
// Zero posture: standing straight, arms along the body; with the base at z = 0.48 h the soles
// are on the ground (z = 0).

#include <string>

#include "retarget/generators/detail/description_builder.hpp"

namespace retarget {

struct HumanoidParameters {
  double height = 1.04;  // m, iCub's height
  double mass = 33.0;    // kg
  std::string name = "retarget_humanoid";
  // false: the ankles pitch only (the roll joint becomes fixed, the link names stay), as on
  // robots whose soles cannot be held flat when the legs spread
  bool ankleRoll = true;
};

inline ModelDescription humanoidDescription(const HumanoidParameters& p = {}) {
  using detail::translation;
  const double h = p.height, m = p.mass;
  ModelDescription d;
  d.name = p.name;
  d.source = "<generated humanoid>";
  detail::DescriptionBuilder build(d);
  const auto box = [&](const std::string& name, double massFraction, double x, double y, double z,
                       const Vector3& com) {
    build.link(name, detail::boxInertial(massFraction * m, Vector3(x, y, z) * h, com * h));
  };
  const auto rotated = [](double roll, double pitch, double yaw, double x, double y, double z) {
    return Pose{rpy(roll, pitch, yaw), Vector3(x, y, z)};
  };

  // Heights (fractions of h) in the zero posture.
  // The root link sits at hip height, thigh + shank + ankle = 0.48 h above the soles.
  const double thigh = 0.21, shank = 0.21, ankleZ = 0.06;
  const double hipY = 0.07, torsoZ = 0.05, shoulderZ = 0.27, shoulderY = 0.13, neckZ = 0.31;
  const double upperArm = 0.15, foreArm = 0.13, hand = 0.07;
  const double arms = 10.0, legs = 8.0, effort = 40.0;  // rad/s, N·m

  box("root_link", 0.12, 0.10, 0.16, 0.08, Vector3(0, 0, 0.01));
  box("torso_1", 0.01, 0.04, 0.04, 0.04, Vector3(0, 0, 0));
  box("torso_2", 0.01, 0.04, 0.04, 0.04, Vector3(0, 0, 0));
  box("chest", 0.22, 0.12, 0.20, 0.26, Vector3(0, 0, 0.14));
  box("neck_1", 0.005, 0.03, 0.03, 0.03, Vector3(0, 0, 0));
  box("neck_2", 0.005, 0.03, 0.03, 0.03, Vector3(0, 0, 0));
  box("head", 0.07, 0.12, 0.12, 0.14, Vector3(0.01, 0, 0.08));
  build.link("imu_frame");
  build.revolute("torso_pitch", "root_link", "torso_1", translation(0, 0, torsoZ * h),
                 -Vector3::UnitY(), -0.3, 1.2, arms, effort);
  build.revolute("torso_roll", "torso_1", "torso_2", Pose::identity(), Vector3::UnitX(), -0.5, 0.5,
                 arms, effort);
  build.revolute("torso_yaw", "torso_2", "chest", Pose::identity(), Vector3::UnitZ(), -0.9, 0.9,
                 arms, effort);
  build.revolute("neck_pitch", "chest", "neck_1", translation(0, 0, neckZ * h), -Vector3::UnitY(),
                 -0.6, 0.5, arms, effort);
  build.revolute("neck_roll", "neck_1", "neck_2", Pose::identity(), Vector3::UnitX(), -0.35, 0.35,
                 arms, effort);
  build.revolute("neck_yaw", "neck_2", "head", Pose::identity(), Vector3::UnitZ(), -0.8, 0.8, arms,
                 effort);
  build.fixed("head_imu_fixed", "head", "imu_frame", rotated(0.1, 0.2, 0.3, 0.05, 0, 0.08 * h));

  for (const bool left : {false, true}) {
    const std::string s = left ? "l_" : "r_";
    const double y = left ? 1.0 : -1.0;
    // Arm. Flexion is about −y on both sides; abduction and axial rotation mirror: positive
    // roll moves the arm away from the body on either side (axis −x on the right, +x on the
    // left), so that the wide side of the roll range is abduction.
    box(s + "shoulder_1", 0.005, 0.03, 0.03, 0.03, Vector3::Zero());
    box(s + "shoulder_2", 0.005, 0.03, 0.03, 0.03, Vector3::Zero());
    box(s + "upper_arm", 0.03, 0.04, 0.04, upperArm, Vector3(0, 0, -upperArm / 2));
    box(s + "elbow_1", 0.005, 0.03, 0.03, 0.03, Vector3::Zero());
    box(s + "forearm", 0.02, 0.035, 0.035, foreArm, Vector3(0, 0, -foreArm / 2));
    box(s + "wrist_1", 0.002, 0.02, 0.02, 0.02, Vector3::Zero());
    box(s + "hand", 0.008, 0.02, 0.05, hand, Vector3(0, 0, -hand / 2));
    build.link(s + "hand_tip");
    // The shoulder is tilted by 15° about x (as iCub's is), undone below the pitch joint so
    // that the zero posture still hangs the arm straight down.
    build.revolute(s + "shoulder_pitch", "chest", s + "shoulder_1",
                   rotated(y * 0.2618, 0, 0, 0, y * shoulderY * h, shoulderZ * h),
                   -Vector3::UnitY(), -0.7, 3.0, arms, effort);
    build.revolute(s + "shoulder_roll", s + "shoulder_1", s + "shoulder_2",
                   rotated(-y * 0.2618, 0, 0, 0, 0, 0), y * Vector3::UnitX(), -0.2, 2.8, arms,
                   effort);
    build.revolute(s + "shoulder_yaw", s + "shoulder_2", s + "upper_arm", Pose::identity(),
                   -y * Vector3::UnitZ(), -1.0, 1.4, arms, effort);
    build.revolute(s + "elbow", s + "upper_arm", s + "elbow_1", translation(0, 0, -upperArm * h),
                   -Vector3::UnitY(), 0.0, 2.3, arms, effort);
    build.revolute(s + "wrist_prosup", s + "elbow_1", s + "forearm", Pose::identity(),
                   -y * Vector3::UnitZ(), -1.0, 1.0, arms, effort);
    build.revolute(s + "wrist_pitch", s + "forearm", s + "wrist_1", translation(0, 0, -foreArm * h),
                   -Vector3::UnitY(), -1.1, 0.9, arms, effort);
    build.revolute(s + "wrist_yaw", s + "wrist_1", s + "hand", Pose::identity(),
                   -y * Vector3::UnitX(), -0.4, 0.4, arms, effort);
    build.fixed(s + "hand_tip_fixed", s + "hand", s + "hand_tip", translation(0, 0, -hand * h));

    // Leg, toed out by 0.1 rad at the hip.
    box(s + "hip_1", 0.01, 0.04, 0.04, 0.04, Vector3::Zero());
    box(s + "hip_2", 0.01, 0.04, 0.04, 0.04, Vector3::Zero());
    box(s + "upper_leg", 0.09, 0.07, 0.07, thigh, Vector3(0, 0, -thigh / 2));
    box(s + "lower_leg", 0.05, 0.06, 0.06, shank, Vector3(0, 0, -shank / 2));
    box(s + "ankle_1", 0.005, 0.03, 0.03, 0.03, Vector3::Zero());
    box(s + "foot", 0.03, 0.13, 0.06, ankleZ, Vector3(0.02, 0, -ankleZ / 2));
    build.link(s + "sole");
    build.revolute(s + "hip_pitch", "root_link", s + "hip_1", translation(0, y * hipY * h, 0),
                   -Vector3::UnitY(), -0.6, 2.0, legs, effort);
    build.revolute(s + "hip_roll", s + "hip_1", s + "hip_2", Pose::identity(),  // + = abduction
                   y * Vector3::UnitX(), -0.3, 1.4, legs, effort);
    build.revolute(s + "hip_yaw", s + "hip_2", s + "upper_leg", rotated(0, 0, -y * 0.1, 0, 0, 0),
                   -y * Vector3::UnitZ(), -1.2, 1.2, legs, effort);
    build.revolute(s + "knee", s + "upper_leg", s + "lower_leg",
                   rotated(0, 0, y * 0.1, 0, 0, -thigh * h), Vector3::UnitY(), 0.0, 2.2, legs,
                   effort);
    build.revolute(s + "ankle_pitch", s + "lower_leg", s + "ankle_1", translation(0, 0, -shank * h),
                   -Vector3::UnitY(), -0.7, 0.5, legs, effort);
    if (p.ankleRoll)
      build.revolute(s + "ankle_roll", s + "ankle_1", s + "foot", Pose::identity(),
                     -y * Vector3::UnitX(), -0.4, 0.4, legs, effort);
    else
      build.fixed(s + "ankle_fixed", s + "ankle_1", s + "foot", Pose::identity());
    build.fixed(s + "sole_fixed", s + "foot", s + "sole", translation(0, 0, -ankleZ * h));
  }
  return d;
}

}  // namespace retarget
