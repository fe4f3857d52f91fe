# Berkeley Humanoid (MuJoCo Menagerie berkeley_humanoid.xml, MJCF), from Xsens MVN segments or
# BVH. A trunk and two 6-DoF legs: no arms, no head, so only the legs are mapped. Its trunk is
# one rigid body, the pelvis, and faces +x; at zero its legs are spread about 18° and its
# ankles pitched 10°, which the calibration solve takes out against the person's rest pose.
floating_base: true
base: {human: Pelvis, robot: torso}
links:
  - {human: RightUpperLeg, robot: lr_hfe}
  - {human: RightLowerLeg, robot: lr_kfe}
  - {human: RightFoot, robot: lr_faa}
  - {human: LeftUpperLeg, robot: ll_hfe}
  - {human: LeftLowerLeg, robot: ll_kfe}
  - {human: LeftFoot, robot: ll_faa}
calibration:
  - {frame: npose}
  - {frame: tpose}
  - {frame: identity}
  # any other BVH rest pose (an A-pose, say): the posture solved from the T-pose's joints
  - {frame: rest}
# MJCF gives no velocity limits.
joint_velocity_limit: 12.0
# Balance and contacts: the sites LL_FOOT and LR_FOOT sit at the centre of the soles' collision
# boxes (16 × 5.5 cm), level with them.
feet:
  left: {frame: LL_FOOT, size: [0.16, 0.055]}
  right: {frame: LR_FOOT, size: [0.16, 0.055]}
