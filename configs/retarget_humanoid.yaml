# The project's generated humanoid (models/retarget_humanoid.urdf), from Xsens MVN segments.
# Rotations come from calibration: in MVN's N-pose the person stands with the arms along the
# body, as the humanoid does at zero; shoulder roll 1.5708 lifts both arms to a T-pose.
floating_base: true
base: {human: Pelvis, robot: root_link}
links:
  - {human: T8, robot: chest}
  - {human: Head, robot: head}
  - {human: RightUpperArm, robot: r_upper_arm}
  - {human: RightForeArm, robot: r_forearm}
  - {human: RightHand, robot: r_hand}
  - {human: LeftUpperArm, robot: l_upper_arm}
  - {human: LeftForeArm, robot: l_forearm}
  - {human: LeftHand, robot: l_hand}
  - {human: RightUpperLeg, robot: r_upper_leg}
  - {human: RightLowerLeg, robot: r_lower_leg}
  - {human: RightFoot, robot: r_foot}
  - {human: LeftUpperLeg, robot: l_upper_leg}
  - {human: LeftLowerLeg, robot: l_lower_leg}
  - {human: LeftFoot, robot: l_foot}
calibration:
  - {frame: npose}
  - {frame: tpose, joints: {r_shoulder_roll: 1.5708, l_shoulder_roll: 1.5708}}
  - {frame: identity, joints: {r_shoulder_roll: 1.5708, l_shoulder_roll: 1.5708}}
  # any other BVH rest pose (an A-pose, say): the posture solved from the T-pose's joints
  - {frame: rest, joints: {r_shoulder_roll: 1.5708, l_shoulder_roll: 1.5708}}
# Balance and contacts (retarget run --contacts --balance): the soles, 16 × 8 cm.
feet:
  left: {frame: l_sole, size: [0.16, 0.08]}
  right: {frame: r_sole, size: [0.16, 0.08]}
