# dls_ik defaults (also usable as --ros-args --params-file). Units in the node docstring / README.
/**:
  ros__parameters:
    method: dls  # IK solver.
    damping: 0.01  # DLS damping lambda (4.16).
    damping_max: 0.02  # Adaptive DLS: largest lambda.
    epsilon: 0.05  # Adaptive DLS: damp when the smallest singular value is below this.
    transpose_gain: 0.0  # Jacobian-transpose gain alpha; 0 = optimal step.
    nullspace_gain: 1.0  # Pseudoinverse null-space gain on the joint-limit objective.
    closed_loop: true  # CLIK: feed back the pose error (false = open loop, thesis scheme).
    position_gain: 50.0  # CLIK position gain K [1/s]; K / rate must be <= 1.
    orientation_gain: 50.0  # CLIK orientation gain K [1/s]; K / rate must be <= 1.
    max_position_error: 0.02  # Anti-windup: desired pose kept this close to the arm [m].
    max_orientation_error: 0.1  # Anti-windup [rad].
    velocity_scale: 1.0  # Fraction of the joint velocity limits used.
    acceleration_limit: 20.0  # Max joint acceleration of the setpoints [rad/s^2].
    stop_deceleration: 20.0  # Ramp-down on stale input [rad/s^2].
    limit_deceleration: 5.0  # Braking towards a joint position limit [rad/s^2].
    singularity_lower: 60.0  # Condition number where the singularity scale-down starts.
    singularity_hard_stop: 200.0  # Condition number where motion towards a singularity stops.
    accel_filter_tau: 0.01  # Low-pass time constant of the setpoint accelerations [s].
    safety_margin: 0.05  # Keep-out: smallest distance of a link to a volume or another link [m].
    slowdown_distance: 0.15  # Keep-out: approach slowed from this distance on [m]; > safety_margin.
    approach_speed: 0.2  # Keep-out: closing speed let through at slowdown_distance [m/s].
    rate: 100.0  # Setpoint rate [Hz]. One loop rate for the whole graph: config/graph.yaml in the scripts.
    twist_timeout: 0.1  # A twist older than this is stale [s].
    max_linear_speed: 2.0  # A twist faster than this is refused [m/s] (the arm cannot follow: about its joint speed limits times its reach).
    max_angular_speed: 4.0  # A twist turning faster than this is refused [rad/s].
    default_frame: raptor_base  # Frame of twists with an empty header.frame_id.
    revise_twist: 0.02  # A twist that changes the command by more than this on a component [m/s, rad/s] is applied at once: the current period's setpoint is recomputed and sent again; 0 = at the next tick.
    resync_threshold: 0.2  # Resync to joint_states when |measured - commanded| exceeds this on a joint [rad]; 0 = never.
    follow_error: 0.1  # The setpoint leads the measured joints by at most this on a joint [rad]: beyond it the arm is not following (a stalled controller, a braked arm) and nothing is integrated until it is back within (resynced to joint_states after 0.5 s); below resync_threshold; 0 = no bound.
    keep_out_file: ''  # Keep-out volumes YAML; empty = raptor_description config/keep_out.yaml.
    camera_frame: camera  # Name of the camera's frame, a third frame for twist_cmd.
    camera_pose: [0.45, -0.55, -0.2, 0.0, 0.5235987755982988, 0.0]  # The camera in raptor_base: x, y, z [m], roll, pitch, yaw [rad] (URDF rpy; x along the view, z up). Default: the camera housing of keep_out.yaml, looking forward and 30 deg down.
    frame_prefix: ''  # Prefix of the arm's frames, as state_publisher's frame_prefix (e.g. raptor/).
    twist_max_age: 0.5  # A twist stamped longer ago than this is refused [s] (stamp 0 = now).
    twist_max_future: 0.1  # A twist stamped further ahead than this is refused [s].
    state_timeout: 0.05  # joint_states older than this (receipt) hold the IK: nothing is integrated until a fresh one, from which it resyncs [s]; at least 2 periods.
    stabilise: false  # Keep the tool still in the world while the vehicle moves (from vehicle_odometry).
    odometry_timeout: 0.1  # Stabilise only with vehicle_odometry received within this [s].
    stabilise_gain: 10.0  # Gain on the tool pose error against its world target [1/s]; below rate / 2.
    stabilise_max_error: 0.05  # Farther than this from its world pose (joint limit, singularity, keep-out) the tool is not held: the target is retaken there and the status says so [m].
