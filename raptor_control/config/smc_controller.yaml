# Defaults of the smc_controller node (also usable as --ros-args --params-file).
# Units: s, rad, rad/s^2, N m. Gains of the discrete law follow its design rule
# (raptor_control/README.md): omega_z = min(reaching_per_period / control_period, 0.5 / loop_delay).
/**:
  ros__parameters:
    law: discrete  # Control law: 'discrete' (sampled-loop design) or 'thesis' (continuous-time law of the thesis: diverges when sampled).
    control_period: 0.01  # Design period of the discrete law and nominal sample period [s]. One loop rate for the whole graph: config/graph.yaml in the scripts.
    reaching_per_period: 0.3  # Discrete law: reaching-loop pole per period, (lam_z + k/phi) dt.
    loop_delay: 0.0  # Discrete law: loop delay the gains tolerate (state -> torque applied) [s]; caps the reaching rate at 0.5 / loop_delay. 0: no cap. In the scripts: config/graph.yaml.
    k_switch: 5.0  # Discrete law: switching amplitude [rad/s^2] (times the sampled inertia).
    integral_limit: 0.05  # Discrete law: bound of the error integral per joint [rad s].
    effort_limit: [1500.0, 2200.0, 1200.0, 250.0, 135.0, 135.0]  # Torque limit per joint [N m], at most the arm's own (raptor.yaml).
    model_mass_factor: 1.0  # Controller model's link masses times this (robustness runs).
    payload: 0.0  # The payload the controller's model carries at the tool [kg] (sim.sh --payload tells it the arm's); 0 .. 230.
    setpoint_acceleration_limit: 100.0  # A setpoint point with a larger |acceleration| is refused [rad/s^2] (positions and velocities: the arm limits).
    model_file: ''  # Controller model: an identified overlay (raptor_identify) or a whole arm YAML; '' = raptor.yaml. model_mass_factor scales the masses of raptor.yaml's boxes, not of an overlay.
    setpoint_timeout: 0.5  # A setpoint is stale this long after it ends [s].
    hold_recapture: 0.05  # Holding and the arm this far off the held pose -> hold here [rad].
    rejoin_speed: 0.02  # After a gap in the joint_states (a stalled loop, the arm braked meanwhile) the desired position ramps from the measured one to the setpoint at its speed plus this [rad/s].
    state_timeout: 0.05  # No joint_states for this long -> stop commanding, ERROR [s].
    observer: filtered_difference  # Velocity observer used when joint_states carry none.
    observer_kappa: 0.5  # Filtered difference (8.1) weight kappa.
    observer_cutoff: 10.0  # Derivative filter s/((s/wc)+1)^2 corner wc [rad/s].
    observer_jump_threshold: 0.2  # A position step above this re-seeds the observer [rad].
    revise_acceleration: 2.0  # A setpoint whose acceleration differs from the last command's by more than this is answered at once, for the last joint state [rad/s^2]; 0 = at the next state. Off on simulated time (a lock-step plant steps on every command).
    sliding_variable_every: 10  # Publish ~/sliding_variable with every N-th command (each message costs the loop CPU).
