# Keep-out volumes around the Raptor arm: the parts of its own work-class ROV that the arm
# must never touch. Read by dls_ik (parameter keep_out_file; this file is the default) and
# drawn on keep_out_markers. The arm keeps every link `safety_margin` (0.05 m) away from
# them, and from its own non-adjacent links, and slows down within `slowdown_distance`.
#
# A plausible layout, not a drawing of a given vehicle: the arm is mounted at the
# front-starboard corner of the frame, base z up, x forward (the arm's reach at qinit).
#
# Each entry: name, type (box | sphere | cylinder | half_space), frame (raptor_base),
# pose {xyz [m], rpy [rad]: R = Rz(y) Ry(p) Rx(r), as in URDF} and its dimensions [m]:
#   box:        size: [x, y, z]           edge lengths, centred on the pose
#   sphere:     radius
#   cylinder:   radius, length            axis along the pose's z, centred on the pose
#   half_space: (none)                    everything below the pose's x-y plane (-z side)
keep_out:
  - name: vehicle_frame       # the ROV's frame and buoyancy block, behind the arm
    type: box
    frame: raptor_base
    pose: {xyz: [-1.15, 0.0, -0.35], rpy: [0.0, 0.0, 0.0]}
    size: [1.7, 1.6, 1.3]     # x -2.0..-0.3, y -0.8..0.8, z -1.0..0.3
  - name: tool_tray           # the front of the frame below the arm (tool basket, skid front)
    type: box
    frame: raptor_base
    pose: {xyz: [0.15, 0.0, -0.6], rpy: [0.0, 0.0, 0.0]}
    size: [0.9, 1.6, 0.6]     # x -0.3..0.6, z -0.9..-0.3
  - name: camera              # a forward-looking camera housing on the tray, port side
    type: cylinder
    frame: raptor_base
    pose: {xyz: [0.45, -0.55, -0.2], rpy: [0.0, 1.5707963267948966, 0.0]}  # axis along base x
    radius: 0.07
    length: 0.25
  - name: light               # a lamp on the tray, starboard side
    type: sphere
    frame: raptor_base
    pose: {xyz: [0.45, 0.55, -0.2], rpy: [0.0, 0.0, 0.0]}
    radius: 0.08
  - name: skid_plane          # the plane of the skids: nothing below it (the seabed when landed)
    type: half_space
    frame: raptor_base
    pose: {xyz: [0.0, 0.0, -1.0], rpy: [0.0, 0.0, 0.0]}
