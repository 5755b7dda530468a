# Defaults of the trajectory_controller node (also usable as --ros-args --params-file). Units: s, rad, rad/s, rad/s^2, m.
/**:
  ros__parameters:
    rate: 100.0  # The loop rate [Hz]: joint_states and setpoints. One loop rate for the whole graph: config/graph.yaml in the scripts.
    teleop_timeout: 0.15  # No setpoint from a source for this long: it is idle [s].
    pose_timeout: 1.5  # pose_mover silent this long: lost [s].
    hold_period: 0.05  # The hold is re-sent this often when nobody moves the arm [s] (below the consumers' timeouts: rs485_driver's command_timeout 0.1 s).
    stop_deceleration: 5.0  # The arm stops from its last setpoint at this deceleration [rad/s^2].
    handover_acceleration: 5.0  # Largest acceleration the hand-over blend adds [rad/s^2].
    acceleration_limit: 20.0  # A trajectory whose points or path are faster to accelerate is refused [rad/s^2].
    allow_partial_joints_goal: false  # JTC's: goals may name some joints only (the others hold).
    path_tolerance: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]  # JTC's constraints.<joint>.trajectory: position error allowed along the path [rad]; 0 = not checked.
    goal_tolerance: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]  # JTC's constraints.<joint>.goal: position error allowed at the goal [rad]; 0 = not checked.
    stopped_velocity_tolerance: 0.01  # JTC's: speed error allowed at the goal [rad/s] (when joint_states carry velocities).
    goal_time: 0.0  # JTC's constraints.goal_time: the goal tolerance must hold this long after the end [s]; 0 = waited for indefinitely.
    keep_out_file: ''  # Keep-out volumes YAML; empty = raptor_description config/keep_out.yaml.
    safety_margin: 0.05  # A trajectory whose path comes closer to a keep-out volume (or a link to another) is refused [m].
    jaw_tolerance: 0.002  # A gripper goal is reached this close [m].
    allow_stalling: false  # gripper_action_controller's: a jaw stalled short of the goal succeeds (else aborted).
