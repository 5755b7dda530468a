# Named joint poses for pose_mover (raptor_ik): six joint angles [rad] in the order
# raptor_joint1 .. raptor_joint6, each inside the joint limits of raptor_description's
# raptor.yaml (pose_mover refuses the file otherwise). Our choices, not Kraft's: every pose,
# and every straight joint-space path between two of them and from the start pose, keeps the
# arm more than the keep-out safety margin (0.05 m) from the default vehicle volumes and
# from itself (raptor_ik/test/test_ik_pose_moves.py checks it).
poses:
  stow: [0.0, 1.4, -2.5, 1.0, -1.5707963267948966, 0.0]      # folded up and back over the base
  deploy: [0.0, 0.3, -0.6, 0.3, -1.5707963267948966, 0.0]    # reaching forward, tool level
  ready: [0.0, 0.2, -0.9, 0.7, -1.5707963267948966, 0.0]     # forward, tool tilted down to the work
