# Defaults of the sim_plant node (raptor_dynamics); usable with --ros-args --params-file.
/**:
  ros__parameters:
    publish_rate: 100.0  # joint_states rate in realtime mode [Hz]. One loop rate for the whole graph: config/graph.yaml in the scripts.
    integration_dt: 0.001  # Plant integration step [s].
    clock_mode: realtime  # Wall-clock or lock-step simulation.
    control_period: 0.01  # Lock-step: plant time advanced per effort_cmd [s].
    watchdog_timeout: 0.1  # No valid effort_cmd for this long -> stale_action [s].
    gripper_timeout: 0.2  # No valid gripper_cmd for this long -> the jaw stops [s].
    initial_configuration: [0.0, 0.0, 0.0, 0.0, -1.5707963267948966, 0.0]  # Initial joint angles [rad], within the joint limits.
    actuator_gain: 1.0  # Applied torque = gain * effort_cmd + disturbance (an actuator that gives more or less than commanded, within +-50 %; thesis: 0.8).
    disturbance_amplitude: 0.0  # Disturbance amplitude on every joint [N m] (thesis: 0.1; at most 100, below the wrist's 135 N m stall torque).
    disturbance_frequency: 1.0  # Disturbance angular frequency [rad/s].
    end_stops: true  # Inelastic mechanical stops at the joint limits.
    stale_action: brake  # Realtime, no valid effort_cmd (none yet, or none for watchdog_timeout): brake = the arm held (the hydraulic arm closes its valves, a hydraulic lock; the others put brakes on), so that it neither falls while the controller starts nor when its commands stall; zero_effort = zero torque demand, the arm moves under gravity (the torque-plant view).
    lockstep_wait_for_subscribers: 0  # Lock-step: the t = 0 state is held back until joint_states has this many matched subscriptions (e.g. controller + recorder), so that none of them misses the start of the run; 0: no wait.
    lockstep_max_speed: 0.0  # Lock-step: sim time runs at most this many times faster than wall time (the plant waits before it publishes the next state), for listeners slower than the pair; 0: as fast as the pair answers.
    underwater: false  # Buoyancy and quadratic drag (raptor.yaml water section).
    actuator: ideal  # hydraulic = the hydraulic arm: effort_cmd (times actuator_gain) is the torque demand to the arm's torque servo, which drives the valves; joint_states effort is the torque of the measured chamber pressures, published on hydraulic_pressures; linear_valve = the static valve law of hydraulics.py, valve command = actuator_gain * effort_cmd / relief torque; ideal = effort_cmd (times actuator_gain) is the joint torque (a torque source).
    hydraulics_file: ''  # The valves and actuators of actuator hydraulic or linear_valve; '' = the packaged file (raptor_dynamics config/hydraulics.yaml, config/linear_valve.yaml).
    payload: 0.0  # A point mass at the tool [kg], 0 .. 227 (the rated maximum lift).
    pressures_every: 1  # actuator hydraulic: publish hydraulic_pressures with every N-th joint_states (each message costs CPU in the plant and in every subscriber, the recorder among them).
    model_file: ''  # The simulated ('true') arm: an identified overlay (raptor_identify) applied to raptor.yaml, or a whole arm YAML; '' = raptor.yaml.
