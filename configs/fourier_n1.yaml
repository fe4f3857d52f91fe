# Fourier N1 (MuJoCo Menagerie n1.xml, MJCF), from Xsens MVN segments or BVH. At zero N1
# stands with straight legs, its upper arms hanging and its elbows bent 90° (the forearms point
# forward); elbow pitch +π/2 straightens them (N-pose). Shoulder roll is abduction: +π/2 on the
# left, −π/2 on the right (T-pose). Its base_link is the pelvis and faces +x; it has no neck,
# so the head is not mapped, and its forearm twist is at the wrist (wrist yaw).
floating_base: true
base: {human: Pelvis, robot: base_link}
links:
  - {human: T8, robot: torso_link}
  - {human: RightUpperArm, robot: right_upper_arm_yaw_link}
  - {human: RightForeArm, robot: right_lower_arm_pitch_link}
  - {human: RightHand, robot: right_hand_yaw_link}
  - {human: LeftUpperArm, robot: left_upper_arm_yaw_link}
  - {human: LeftForeArm, robot: left_lower_arm_pitch_link}
  - {human: LeftHand, robot: left_hand_yaw_link}
  - {human: RightUpperLeg, robot: right_thigh_yaw_link}
  - {human: RightLowerLeg, robot: right_shank_pitch_link}
  - {human: RightFoot, robot: right_foot_pitch_link}
  - {human: LeftUpperLeg, robot: left_thigh_yaw_link}
  - {human: LeftLowerLeg, robot: left_shank_pitch_link}
  - {human: LeftFoot, robot: left_foot_pitch_link}
calibration:
  - {frame: npose, joints: {left_elbow_pitch_joint: 1.5708, right_elbow_pitch_joint: 1.5708}}
  - {frame: tpose, joints: {left_shoulder_roll_joint: 1.5708, right_shoulder_roll_joint: -1.5708,
                            left_elbow_pitch_joint: 1.5708, right_elbow_pitch_joint: 1.5708}}
  - {frame: identity, joints: {left_shoulder_roll_joint: 1.5708,
                               right_shoulder_roll_joint: -1.5708,
                               left_elbow_pitch_joint: 1.5708, right_elbow_pitch_joint: 1.5708}}
  # any other BVH rest pose (an A-pose, say): the posture solved from the T-pose's joints
  - {frame: rest, joints: {left_shoulder_roll_joint: 1.5708, right_shoulder_roll_joint: -1.5708,
                           left_elbow_pitch_joint: 1.5708, right_elbow_pitch_joint: 1.5708}}
# MJCF gives no velocity limits.
joint_velocity_limit: 12.0
# Balance and contacts: the feet collide through meshes only, which are not in the file. The
# sole is the foot's inertia read as a uniform box (0.528 kg; principal moments 1.83e-3,
# 1.68e-3, 2.54e-4 kg m²): 19 × 7 × 3.5 cm about its centre of mass (0.031, 0, −0.032), so the
# sole is 4.9 cm below the ankle. Check it against the real foot.
feet:
  left: {frame: left_foot_pitch_link, size: [0.19, 0.07], offset: [0.031, 0, -0.049]}
  right: {frame: right_foot_pitch_link, size: [0.19, 0.07], offset: [0.031, 0, -0.049]}
