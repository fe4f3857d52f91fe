# iCub (robotology/icub-models iCubGazeboV2_5), from Xsens MVN segments or BVH.
# At zero iCub stands with the arms along the body (an N-pose); its root_link faces −x.
# Shoulder roll is abduction on both arms: 1.5708 lifts them to a T-pose.
floating_base: true
robot_forward: [-1, 0, 0]   # root_link faces −x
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
# Balance and contacts (retarget run --contacts --balance): the soles, 12 × 6 cm.
feet:
  left: {frame: l_sole, size: [0.12, 0.06]}
  right: {frame: r_sole, size: [0.12, 0.06]}
