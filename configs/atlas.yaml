# Atlas (DRC, Drake atlas_convex_hull.urdf), from Xsens MVN segments or BVH. At zero Atlas holds
# its arms out sideways (a T-pose); shoulder x ∓π/2 lowers them (N-pose).
floating_base: true
base: {human: Pelvis, robot: pelvis}
links:
  - {human: T8, robot: utorso}
  - {human: Head, robot: head}
  - {human: RightShoulder, robot: r_clav, optional: true}
  - {human: RightUpperArm, robot: r_uarm}
  - {human: RightForeArm, robot: r_larm}
  - {human: RightHand, robot: r_hand}
  - {human: LeftShoulder, robot: l_clav, optional: true}
  - {human: LeftUpperArm, robot: l_uarm}
  - {human: LeftForeArm, robot: l_larm}
  - {human: LeftHand, robot: l_hand}
  - {human: RightUpperLeg, robot: r_uleg}
  - {human: RightLowerLeg, robot: r_lleg}
  - {human: RightFoot, robot: r_foot}
  - {human: LeftUpperLeg, robot: l_uleg}
  - {human: LeftLowerLeg, robot: l_lleg}
  - {human: LeftFoot, robot: l_foot}
calibration:   # ely π/2: Atlas's elbows then bend forward, as a person's do in these poses
  - {frame: tpose, joints: {l_arm_ely: 1.5708, r_arm_ely: 1.5708}}
  - {frame: identity, joints: {l_arm_ely: 1.5708, r_arm_ely: 1.5708}}
  - {frame: npose, joints: {l_arm_shx: -1.5708, r_arm_shx: 1.5708, l_arm_ely: 1.5708,
                            r_arm_ely: 1.5708}}
  # any other BVH rest pose (an A-pose, say): the posture solved from the T-pose's joints
  - {frame: rest, joints: {l_arm_ely: 1.5708, r_arm_ely: 1.5708}}
# Balance and contacts (retarget run --contacts --balance): Atlas has no sole link; the sole
# centre is Drake's l_foot_sole / r_foot_sole <frame> point of the same file. 24 × 12 cm.
feet:
  left: {frame: l_foot, size: [0.24, 0.12], offset: [0.0426, 0.0017, -0.07645]}
  right: {frame: r_foot, size: [0.24, 0.12], offset: [0.0426, -0.0017, -0.07645]}
