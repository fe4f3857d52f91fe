#pragma once
// The link map (design.md §2.1): which robot link follows which human segment, through which
// constant rotation Hi_R_Ri, with which weight and gain. The desired orientation of robot link
// i is I_R*_Ri = I_R_Hi · Hi_R_Ri; its desired angular velocity is I_ω_Hi unchanged.

#include <limits>
#include <string>
#include <vector>

#include "retarget/lie/so3.hpp"

namespace retarget {

/// Gain that closes the whole orientation error in one step (K = 1/dt): the default.
inline constexpr double kDeadbeatGain = std::numeric_limits<double>::infinity();

struct MappedLink {
  std::string robotLink;                // a link (frame) of the robot model
  int segment = -1;                     // index of the human segment in HumanFrame
  Matrix3 H_R_R = Matrix3::Identity();  // human segment frame → robot link frame
  double weight = 1.0;                  // w_i ≥ 0 in Σ w_i ‖V_i + K_i E_i‖²
  double gain = kDeadbeatGain;          // K_i in 1/s; the step uses min(K_i, 1/dt)
};

struct LinkMap {
  std::vector<std::string> segments;  // human segment names; index = HumanFrame segment index
  std::vector<MappedLink> links;
  /// The mapped link whose human segment gives the heading (the pelvis, usually) for the
  /// alignment done by Retargeter::initialize; −1: the mapped link on the robot's root body, if
  /// there is one.
  int headingLink = -1;
  /// Rotation applied to every human datum (orientations, angular velocities, positions) before
  /// it becomes a target: the human's world turned into the robot's. Calibration sets it to
  /// the yaw that makes the person face where the robot faces (a person facing +x retargeted
  /// onto a robot whose base faces −x, as iCub's does, must be turned by π, or "arm forward"
  /// would become "arm backward").
  Matrix3 robotWorld_R_humanWorld = Matrix3::Identity();
  /// Fixed base: the segment (the pelvis) whose turning about the vertical setTargets takes out
  /// of every frame — the robot cannot turn with the person, so a person who turns would
  /// otherwise drag every arm target round; −1: none. The frame is turned so that this
  /// segment's heading (its x axis, in the robot's world) stays at `turnReferenceYaw`.
  int turnSegment = -1;
  double turnReferenceYaw = 0.0;

  /// The first mapped link that follows segment `segment` (by name); nullptr when none does.
  const MappedLink* linkFollowing(const std::string& segment) const {
    for (const MappedLink& link : links)
      if (link.segment >= 0 && link.segment < static_cast<int>(segments.size()) &&
          segments[static_cast<std::size_t>(link.segment)] == segment)
        return &link;
    return nullptr;
  }

  /// Adds a link; the segment is added to `segments` when new. Returns the link's index.
  int add(const std::string& segment, const std::string& robotLink,
          const Matrix3& H_R_R = Matrix3::Identity(), double weight = 1.0,
          double gain = kDeadbeatGain) {
    int index = -1;
    for (int i = 0; i < static_cast<int>(segments.size()); ++i)
      if (segments[i] == segment) index = i;
    if (index < 0) {
      index = static_cast<int>(segments.size());
      segments.push_back(segment);
    }
    links.push_back({robotLink, index, H_R_R, weight, gain});
    return static_cast<int>(links.size()) - 1;
  }
};

}  // namespace retarget
