# Defaults of the smc_controller node (also usable as --ros-args --params-file).
# Units: s, rad, rad/s^2, N m. Gains of the discrete law follow its design rule
# (raptor_control/README.md): omega_z = min(reaching_per_period / control_period, 0.5 / loop_delay).
/**:
  ros__parameters:
    law: discrete                  # discrete | thesis (thesis: continuous-time only, diverges sampled)
    control_period: 0.01           # [s] design period of the discrete law (100 Hz, the loop rate)
    reaching_per_period: 0.3       # (lam_z + k/phi) * dt
    loop_delay: 0.0                # [s] state -> torque delay the gains tolerate (0: no cap; sim.sh: 0.02)
    k_switch: 5.0                  # [rad/s^2] switching amplitude
    integral_limit: 0.05           # [rad s]
    effort_limit: [1500.0, 2200.0, 1200.0, 250.0, 135.0, 135.0]   # [N m], raptor.yaml limits
    model_mass_factor: 1.0         # controller model masses x this (robustness runs)
    setpoint_acceleration_limit: 100.0  # a setpoint point beyond this |acceleration| is refused [rad/s^2]
    model_file: ''                 # identified overlay (raptor_identify) or arm YAML; '' = raptor.yaml
    setpoint_timeout: 0.5          # [s]
    hold_recapture: 0.05           # [rad] arm this far off the held pose -> hold where it is
    state_timeout: 0.05            # [s]
    observer: filtered_difference  # filtered_difference | derivative_filter
    observer_kappa: 0.5
    observer_cutoff: 10.0          # [rad/s]
    observer_jump_threshold: 0.2   # [rad]
    revise_acceleration: 2.0       # a setpoint changing the acceleration by more than this [rad/s^2] is answered at once
    sliding_variable_every: 10     # ~/sliding_variable with every N-th command
