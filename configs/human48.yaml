# IIT's Xsens-style human model (robotology/human-gazebo humanSubject01_48dof.urdf), whose
# links are the 23 MVN segments with the MVN segment frames; its zero posture is a T-pose.
# Its URDF limits are placeholders (±10 rad, 1 rad/s), so the velocity limit is replaced.
floating_base: true
base: {human: Pelvis, robot: Pelvis}
links:
  - {human: L5, robot: L5, optional: true}
  - {human: L3, robot: L3, optional: true}
  - {human: T12, robot: T12, optional: true}
  - {human: T8, robot: T8}
  - {human: Neck, robot: Neck, optional: true}
  - {human: Head, robot: Head}
  - {human: RightShoulder, robot: RightShoulder, optional: true}
  - {human: RightUpperArm, robot: RightUpperArm}
  - {human: RightForeArm, robot: RightForeArm}
  - {human: RightHand, robot: RightHand}
  - {human: LeftShoulder, robot: LeftShoulder, optional: true}
  - {human: LeftUpperArm, robot: LeftUpperArm}
  - {human: LeftForeArm, robot: LeftForeArm}
  - {human: LeftHand, robot: LeftHand}
  - {human: RightUpperLeg, robot: RightUpperLeg}
  - {human: RightLowerLeg, robot: RightLowerLeg}
  - {human: RightFoot, robot: RightFoot}
  - {human: RightToe, robot: RightToe, optional: true}
  - {human: LeftUpperLeg, robot: LeftUpperLeg}
  - {human: LeftLowerLeg, robot: LeftLowerLeg}
  - {human: LeftFoot, robot: LeftFoot}
  - {human: LeftToe, robot: LeftToe, optional: true}
calibration:
  - {frame: identity}     # MVNX: every segment frame world-aligned, the model's zero
  - {frame: tpose}        # MVNX T-pose; BVH rest poses that are T-poses
  - {frame: npose, joints: {jRightShoulder_rotx: 1.5708, jLeftShoulder_rotx: -1.5708}}
  # any other BVH rest pose (an A-pose, say): the posture solved from the T-pose's joints
  - {frame: rest}
joint_velocity_limit: 12.566
