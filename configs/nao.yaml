# NAO V5 (ros-naoqi nao_robot nao_V50.urdf), from Xsens MVN segments or BVH. NAO's trunk is
# one rigid body (torso) and its zero posture holds the arms straight forward; shoulder pitch
# π/2 lowers them (N-pose), shoulder roll ±π/2 spreads them (T-pose; beyond NAO's range, which
# only calibration uses). With the arms down, elbow yaw ∓π/2 turns NAO's elbows so that they
# bend forward, as a person's do in the N-pose. RHipYawPitch mimics LHipYawPitch (the model layer honours it).
floating_base: true
base: {human: Pelvis, robot: torso}
links:
  - {human: Head, robot: Head}
  - {human: RightUpperArm, robot: RBicep}
  - {human: RightForeArm, robot: RForeArm}
  - {human: RightHand, robot: r_wrist}
  - {human: LeftUpperArm, robot: LBicep}
  - {human: LeftForeArm, robot: LForeArm}
  - {human: LeftHand, robot: l_wrist}
  - {human: RightUpperLeg, robot: RThigh}
  - {human: RightLowerLeg, robot: RTibia}
  - {human: RightFoot, robot: r_ankle}
  - {human: LeftUpperLeg, robot: LThigh}
  - {human: LeftLowerLeg, robot: LTibia}
  - {human: LeftFoot, robot: l_ankle}
calibration:
  - {frame: npose, joints: {LShoulderPitch: 1.5708, RShoulderPitch: 1.5708,
                            LElbowYaw: -1.5708, RElbowYaw: 1.5708}}
  - {frame: tpose, joints: {LShoulderRoll: 1.5708, RShoulderRoll: -1.5708}}
  - {frame: identity, joints: {LShoulderRoll: 1.5708, RShoulderRoll: -1.5708}}
  # any other BVH rest pose (an A-pose, say): the posture solved from the T-pose's joints
  - {frame: rest, joints: {LShoulderRoll: 1.5708, RShoulderRoll: -1.5708}}
