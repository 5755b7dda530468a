# Kraft Raptor hydraulic manipulator: the single source of truth for the arm.
# Units: SI (m, kg, rad, s, N m). Numbers follow the thesis (thesis ch. 3);
# limits are documented estimates (the public figures give no per-joint range).
# urdf/raptor.urdf is generated from this file by `raptor_urdf_generate` and a
# test fails when the committed URDF drifts from it.

gravity: [0.0, 0.0, -9.81]          # base z axis up [m/s^2]
box_cross_section: [0.127, 0.127]   # every link is a homogeneous box of this section [m] (3.40)
initial_configuration: [0.0, 0.0, 0.0, 0.0, -1.5707963267948966, 0.0]  # qinit [rad]: arm straight and horizontal

# Standard (Spong) DH: A_i = Rz(theta_i + theta_offset) Tz(d) Tx(a) Rx(alpha).
# com: centre of mass in DH frame i [m]; long_axis: box long side in frame i;
# length: box length L_i [m]; colour: RGBA in [0, 1] of its URDF visual. Link 6's centre
# of mass is L5 + L6/2 from the wrist along z5 (3.45); d6 beyond L5 + L6 is massless tool
# length. The URDF draws each link as its box (visual and collision geometry).
links:
  - name: raptor_link1
    dh: {a: 0.153, alpha: 1.5707963267948966, d: 0.0, theta_offset: 0.0}
    mass: 7.32
    length: 0.153
    long_axis: x
    com: [-0.0765, 0.0, 0.0]
    colour: [0.25, 0.25, 0.27, 1.0]
  - name: raptor_link2
    dh: {a: 0.663, alpha: 0.0, d: 0.0, theta_offset: 0.0}
    mass: 31.90
    length: 0.663
    long_axis: x
    com: [-0.3315, 0.0, 0.0]
    colour: [0.95, 0.70, 0.10, 1.0]
  - name: raptor_link3
    dh: {a: 0.401, alpha: 0.0, d: 0.0, theta_offset: 0.0}
    mass: 19.30
    length: 0.401
    long_axis: x
    com: [-0.2005, 0.0, 0.0]
    colour: [0.95, 0.70, 0.10, 1.0]
  - name: raptor_link4
    dh: {a: 0.121, alpha: 1.5707963267948966, d: 0.0, theta_offset: 0.0}
    mass: 13.30
    length: 0.121
    long_axis: x
    com: [-0.0605, 0.0, 0.0]
    colour: [0.25, 0.25, 0.27, 1.0]
  - name: raptor_link5
    dh: {a: 0.0, alpha: -1.5707963267948966, d: 0.0, theta_offset: 0.0}
    mass: 1.20
    length: 0.179
    long_axis: z
    com: [0.0, 0.0, 0.0895]
    colour: [0.55, 0.56, 0.58, 1.0]
  - name: raptor_link6
    dh: {a: 0.0, alpha: 0.0, d: 0.480, theta_offset: 0.0}
    mass: 1.95
    length: 0.179
    long_axis: z
    com: [0.0, 0.0, -0.2115]
    colour: [0.78, 0.79, 0.80, 1.0]

# Joints raptor_joint1..6 in order. Estimates, not Kraft figures:
# - position: +-120 deg azimuth, +-110 deg shoulder, +-150 deg elbow,
#   +-110 deg wrist pitch, +-170 deg wrist yaw, +-180 deg wrist roll (the real
#   roll is continuous; a range keeps setpoints bounded).
# - velocity: typical hydraulic-arm joint speeds (about 60 deg/s proximal).
# - effort: shoulder sized for 91 kg at full reach (1.8 m) plus the arm's own
#   457 N m; wrist torque 135 N m is the public figure.
# viscous_friction: F(qd) = b qd on every joint [N m s/rad] (7.7).
joints:
  names: [raptor_joint1, raptor_joint2, raptor_joint3, raptor_joint4, raptor_joint5, raptor_joint6]
  position_lower: [-2.0944, -1.9199, -2.6180, -1.9199, -2.9671, -3.1416]
  position_upper: [2.0944, 1.9199, 2.6180, 1.9199, 2.9671, 3.1416]
  velocity: [1.0, 1.0, 1.2, 1.5, 1.5, 2.0]
  effort: [1500.0, 2200.0, 1200.0, 250.0, 135.0, 135.0]
  viscous_friction: [50.0, 50.0, 50.0, 50.0, 50.0, 50.0]

# The jaw (the gripper, thesis 3.5): a hydraulic prismatic function commanded by rate on
# gripper_cmd (-1 close .. +1 open, 0 stop). Estimates, not Kraft figures: opening 0 (closed)
# .. 0.20 m, 0.1 m/s at full command, the valve's first-order time constant 0.1 s, grip force
# 1000 N. joint_states carries the opening [m] as `name`. The URDF draws the moving jaw as a
# box of `size` [m] (tool x, y, z) of `mass` [kg] on a prismatic joint along the tool x axis,
# the box reaching from the flange along the tool z axis; its mass is not in the arm dynamics.
jaw:
  name: raptor_jaw
  position_lower: 0.0
  position_upper: 0.20
  velocity: 0.1
  effort: 1000.0
  time_constant: 0.1
  initial_opening: 0.0
  size: [0.03, 0.08, 0.20]
  mass: 2.0
  colour: [0.78, 0.79, 0.80, 1.0]

# Underwater effects, off by default so that the thesis (in-air) model is the default.
# Displaced volumes are m_i / 2481 kg/m^3 (one mean arm density), so that the net
# weight in water is 75 kg - 1025 kg/m^3 * 0.0302 m^3 = 44 kg, the public figure;
# the centre of buoyancy is the centre of mass (uniform density).
# Drag: F = -1/2 rho Cd A |v_n| v_n on each link, v_n the velocity normal to the
# link's long axis at its volume centre, A = box width x length; Cd of a square
# section in cross-flow (about 1.05-2.0, 1.2 taken).
water:
  enabled: false
  density: 1025.0
  displaced_volume: [0.002950, 0.012858, 0.007779, 0.005361, 0.000484, 0.000786]
  drag_coefficient: [1.2, 1.2, 1.2, 1.2, 1.2, 1.2]
