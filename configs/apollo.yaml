# Apptronik Apollo (MuJoCo Menagerie apptronik_apollo.xml, MJCF), from Xsens MVN segments or BVH.
# At zero Apollo stands with straight legs and its arms hanging (an N-pose); its base_link is
# the pelvis and faces +x. Shoulder aa is abduction: +π/2 on the left, −π/2 on the right lift
# the arms to a T-pose. The forearm's twist is the wrist roll, so ForeArm is the link after it.
floating_base: true
base: {human: Pelvis, robot: base_link}
links:
  - {human: T8, robot: torso_link}
  - {human: Head, robot: neck_pitch_link}
  - {human: RightUpperArm, robot: r_shoulder_fe_link}
  - {human: RightForeArm, robot: r_wrist_roll_link}
  - {human: RightHand, robot: r_wrist_pitch_link}
  - {human: LeftUpperArm, robot: l_shoulder_fe_link}
  - {human: LeftForeArm, robot: l_wrist_roll_link}
  - {human: LeftHand, robot: l_wrist_pitch_link}
  - {human: RightUpperLeg, robot: r_hip_fe_link}
  - {human: RightLowerLeg, robot: r_knee_fe_link}
  - {human: RightFoot, robot: r_foot_link}
  - {human: LeftUpperLeg, robot: l_hip_fe_link}
  - {human: LeftLowerLeg, robot: l_knee_fe_link}
  - {human: LeftFoot, robot: l_foot_link}
calibration:
  - {frame: npose}
  - {frame: tpose, joints: {l_shoulder_aa: 1.5708, r_shoulder_aa: -1.5708}}
  - {frame: identity, joints: {l_shoulder_aa: 1.5708, r_shoulder_aa: -1.5708}}
  # any other BVH rest pose (an A-pose, say): the posture solved from the T-pose's joints
  - {frame: rest, joints: {l_shoulder_aa: 1.5708, r_shoulder_aa: -1.5708}}
# MJCF gives no velocity limits.
joint_velocity_limit: 12.0
# Balance and contacts: the file's sole corner sites (*_foot_fr, _br, _fl, _bl) sit in one frame
# level with the sole, 20 × 8.5 cm; the sole's centre is 10 × 4.25 cm from the back corner.
feet:
  left: {frame: l_foot_bl, size: [0.2, 0.085], offset: [0.1, 0.0425, 0]}
  right: {frame: r_foot_bl, size: [0.2, 0.085], offset: [0.1, 0.0425, 0]}
