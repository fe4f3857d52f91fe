# Baxter (RethinkRobotics baxter_common baxter.urdf): fixed base, head pan and two 7-DoF arms;
# the legs and trunk of the person are not used. At zero Baxter's arms point forward-outward at
# 45°; s0 ±π/4 turns them sideways (T-pose), s1 π/2 lowers them (N-pose).
floating_base: false
links:
  - {human: Head, robot: head}
  - {human: RightUpperArm, robot: right_upper_elbow}
  - {human: RightForeArm, robot: right_lower_forearm}
  - {human: RightHand, robot: right_hand}
  - {human: LeftUpperArm, robot: left_upper_elbow}
  - {human: LeftForeArm, robot: left_lower_forearm}
  - {human: LeftHand, robot: left_hand}
calibration:   # e0 ∓π/2: Baxter's elbows then bend forward, as a person's do in these poses
  - {frame: npose, joints: {left_s1: 1.5708, right_s1: 1.5708, left_e0: -1.5708,
                            right_e0: 1.5708}}
  - {frame: tpose, joints: {left_s0: 0.7854, right_s0: -0.7854, left_e0: -1.5708,
                            right_e0: 1.5708}}
  - {frame: identity, joints: {left_s0: 0.7854, right_s0: -0.7854, left_e0: -1.5708,
                               right_e0: 1.5708}}
  # any other BVH rest pose (an A-pose, say): the posture solved from the T-pose's joints
  - {frame: rest, joints: {left_s0: 0.7854, right_s0: -0.7854, left_e0: -1.5708,
                           right_e0: 1.5708}}
