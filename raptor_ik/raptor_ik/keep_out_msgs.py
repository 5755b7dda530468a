"""ROS messages of the keep-out volumes: the MarkerArray that draws them and the clearance state.

- `volume_markers(volumes)`: visualization_msgs/MarkerArray, one shape per volume (box,
  sphere, cylinder; a half-space as a thin 4 m x 4 m slab whose top face is its plane) and
  its name as a label, in raptor_base, translucent. dls_ik publishes it once, latched, on
  `keep_out_markers`.
- `clearance_array(...)`: diagnostic_msgs/DiagnosticArray with one status: the closest pair
  (values `link`, `obstacle`, `distance` [m]), the margin and slow-down distance, how many
  pairs are within it and whether the keep-out stage changed the rates. Level OK beyond
  the slow-down distance, WARN within it, ERROR inside the margin. dls_ik publishes it on
  `keep_out_clearance` (`ros.clearance_publisher.ClearancePublisher`: every step while the
  keep-out stage acts, at once on a change of level, at 10 Hz otherwise; raptor_report plots
  `distance` over time).
"""

from __future__ import annotations

from typing import Sequence

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import Point, Pose, Quaternion, Vector3
import pinocchio as pin
from std_msgs.msg import ColorRGBA
from visualization_msgs.msg import Marker, MarkerArray

from raptor_description.ros.diagnostics import diagnostic_status, ERROR, OK, WARN
from raptor_ik.avoidance import Clearance
from raptor_ik.keep_out import Volume

#: Side [m] and thickness [m] of the slab drawn for a half-space.
HALF_SPACE_SIDE = 4.0
HALF_SPACE_THICKNESS = 0.01
VOLUME_COLOUR = ColorRGBA(r=0.9, g=0.2, b=0.1, a=0.35)
LABEL_COLOUR = ColorRGBA(r=1.0, g=1.0, b=1.0, a=0.9)


def _pose(volume: Volume, offset_z: float = 0.0) -> Pose:
    m = volume.placement()
    p = m.translation + m.rotation[:, 2] * offset_z
    x, y, z, w = pin.Quaternion(m.rotation).coeffs()
    return Pose(
        position=Point(x=float(p[0]), y=float(p[1]), z=float(p[2])),
        orientation=Quaternion(x=float(x), y=float(y), z=float(z), w=float(w)),
    )


def volume_marker(volume: Volume, marker_id: int, frame: str) -> Marker:
    """Return the shape marker of one volume (ns `keep_out`)."""
    m = Marker(
        ns='keep_out', id=marker_id, action=Marker.ADD, frame_locked=True, color=VOLUME_COLOUR
    )
    m.header.frame_id = frame
    if volume.type == 'box':
        m.type, m.pose = Marker.CUBE, _pose(volume)
        m.scale = Vector3(x=volume.size[0], y=volume.size[1], z=volume.size[2])
    elif volume.type == 'sphere':
        m.type, m.pose = Marker.SPHERE, _pose(volume)
        m.scale = Vector3(x=2 * volume.radius, y=2 * volume.radius, z=2 * volume.radius)
    elif volume.type == 'cylinder':
        m.type, m.pose = Marker.CYLINDER, _pose(volume)
        m.scale = Vector3(x=2 * volume.radius, y=2 * volume.radius, z=volume.length)
    else:
        m.type, m.pose = Marker.CUBE, _pose(volume, -HALF_SPACE_THICKNESS / 2)
        m.scale = Vector3(x=HALF_SPACE_SIDE, y=HALF_SPACE_SIDE, z=HALF_SPACE_THICKNESS)
    return m


def volume_markers(volumes: Sequence[Volume]) -> MarkerArray:
    """Every volume's shape (ns keep_out) and name label (ns keep_out_labels), ids 0..n-1."""
    markers = []
    for i, v in enumerate(volumes):
        shape = volume_marker(v, i, v.frame)
        label = Marker(
            ns='keep_out_labels',
            id=i,
            type=Marker.TEXT_VIEW_FACING,
            action=Marker.ADD,
            frame_locked=True,
            text=v.name,
            color=LABEL_COLOUR,
            scale=Vector3(z=0.06),
        )
        label.header.frame_id = v.frame
        label.pose = _pose(v)
        markers += [shape, label]
    return MarkerArray(markers=markers)


def clearance_level(distance: float, margin: float, slowdown: float) -> int:
    """OK beyond the slow-down distance, WARN within it, ERROR inside the margin."""
    if distance < margin:
        return ERROR
    return WARN if distance < slowdown else OK


def clearance_array(
    name: str, clearance: Clearance, margin: float, slowdown: float, stamp
) -> DiagnosticArray:
    """Return the keep-out state of one step (module docstring).

    `stamp` a builtin_interfaces/Time.
    """
    c = clearance.closest
    values = {
        'link': c.name_a if c else '',
        'obstacle': c.name_b if c else '',
        'distance': f'{c.distance:.6f}' if c else 'inf',
        'safety_margin': f'{margin:g}',
        'slowdown_distance': f'{slowdown:g}',
        'pairs_within_slowdown': clearance.near,
        'limited': str(clearance.limited).lower(),
        'pairs_computed': clearance.pairs_read,
    }
    if c is None:
        level, message = OK, 'no collision pairs'
    else:
        level = clearance_level(c.distance, margin, slowdown)
        message = f'closest {c.name_a} - {c.name_b} {c.distance:.3f} m' + (
            ' (slowed)' if clearance.limited else ''
        )
    msg = DiagnosticArray(status=[diagnostic_status(name, 'kraft_raptor', level, message, values)])
    msg.header.stamp = stamp
    msg.header.frame_id = 'raptor_base'
    return msg
