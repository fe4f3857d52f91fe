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
  # any other BVH rest pose (an A-pose, say): the posture solved from the T-pose's joints
  - {frame: rest, joints: {r_shoulder_roll: 1.5708, l_shoulder_roll: 1.5708}}
# Balance and contacts (retarget run --contacts --balance): the soles, 12 × 6 cm.
feet:
  left: {frame: l_sole, size: [0.12, 0.06]}
  right: {frame: r_sole, size: [0.12, 0.06]}
# The URDF gives the torso, neck and arm joints a velocity limit of 50000 rad/s, a placeholder:
# steps that fast turn a joint by radians in one tick, far beyond what the step's linearisation
# holds (with balance the CoM then left the soles by 5 cm on 05_14_daz). 20 rad/s instead: at
# the 480 steps per second of contacts, at most 0.04 rad per step.
joints:
  torso_pitch: {velocity: 20}
  torso_roll: {velocity: 20}
  torso_yaw: {velocity: 20}
  neck_pitch: {velocity: 20}
  neck_roll: {velocity: 20}
  neck_yaw: {velocity: 20}
  r_shoulder_pitch: {velocity: 20}
  r_shoulder_roll: {velocity: 20}
  r_shoulder_yaw: {velocity: 20}
  r_elbow: {velocity: 20}
  r_wrist_prosup: {velocity: 20}
  r_wrist_pitch: {velocity: 20}
  r_wrist_yaw: {velocity: 20}
  l_shoulder_pitch: {velocity: 20}
  l_shoulder_roll: {velocity: 20}
  l_shoulder_yaw: {velocity: 20}
  l_elbow: {velocity: 20}
  l_wrist_prosup: {velocity: 20}
  l_wrist_pitch: {velocity: 20}
  l_wrist_yaw: {velocity: 20}
