# Tether tuning of the split graph (topside.sh / rov.sh pass this file to every node;
# a later --params-file overrides it). The loop closes on the ROV: only setpoints (and
# the jaw's gripper_cmd) go down the tether and joint states come up; torques never cross it.
/**/smc_controller:
  ros__parameters:
    # A one-point setpoint is valid this long after its receipt on the ROV [s]. dls_ik
    # sends 100 per second, so 0.25 s bridges jitter and ~25 lost messages in a row;
    # once it passes (link dropped, topside dead) the arm holds the pose measured then.
    setpoint_timeout: 0.25
/**/dls_ik:
  ros__parameters:
    # The joystick and dls_ik are both topside: twists do not cross the tether.
    twist_timeout: 0.15        # a twist older than this is stale [s] -> ramp down
    stop_deceleration: 5.0     # ramp-down of the joint rates on stale input [rad/s^2]
    acceleration_limit: 5.0    # also the ramp-down after the deadman's zero twist [rad/s^2]
    # dls_ik sees the arm one round trip late (2 x delay): at 1 rad/s and 200 ms each
    # way the measured joints trail the command by ~0.4 rad, which must not count as a
    # divergence (the default 0.2 rad would resync on every fast move).
    resync_threshold: 0.5
    # The same lag must not count as an arm that stopped following (hold, 0.1 rad locally).
    follow_error: 0.45
