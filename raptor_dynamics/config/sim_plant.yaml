# Defaults of the sim_plant node (raptor_dynamics); usable with --ros-args --params-file.
/**:
  ros__parameters:
    publish_rate: 100.0          # joint_states rate in realtime mode [Hz] (the loop rate)
    integration_dt: 0.001        # plant step [s] (1 kHz)
    clock_mode: realtime         # realtime | lockstep
    control_period: 0.01         # lock-step: plant time per effort_cmd [s]
    watchdog_timeout: 0.1        # no valid effort_cmd for this long -> stale_action [s]
    gripper_timeout: 0.2         # no valid gripper_cmd for this long -> the jaw stops [s]
    initial_configuration: [0.0, 0.0, 0.0, 0.0, -1.5707963267948966, 0.0]  # qinit [rad]
    actuator_gain: 1.0           # applied = gain * effort_cmd + disturbance
    disturbance_amplitude: 0.0   # [N m] on every joint (thesis: 0.1)
    disturbance_frequency: 1.0   # [rad/s]
    end_stops: true              # inelastic stops at the joint limits
    stale_action: brake          # realtime, no valid effort_cmd (none yet or stale): brake | zero_effort
    lockstep_wait_for_subscribers: 0  # lockstep: t = 0 held back until this many joint_states subscribers
    underwater: false            # buoyancy + quadratic drag
    actuator: ideal              # ideal (effort_cmd = torque) | hydraulic (effort_cmd drives the valve model)
    hydraulics_file: ''          # valve parameters for actuator hydraulic; '' = config/hydraulics.yaml
    model_file: ''               # the simulated arm: identified overlay or arm YAML; '' = raptor.yaml
