"""The frames a commanded twist may be given in, and the camera's (pure numpy).

A twist in `raptor_base` is used as it is; in `raptor_tool` RateIK rotates it by the flange
orientation; in the camera's frame, a frame fixed on the vehicle at `camera_pose` relative to
raptor_base (x, y, z [m], then URDF roll, pitch, yaw [rad]; ROS body axes: x along the view,
y left, z up, not the optical frame), both parts are rotated into raptor_base: the tool point
moves along the camera's axes, so stick forward (+x) moves the tool away from the camera.
The position places the frame (on /tf_static); a twist at the tool point turns with the
camera's orientation only.
"""

from __future__ import annotations

from dataclasses import dataclass
import math
from typing import Sequence

import numpy as np

from raptor_description.urdf_gen import BASE_FRAME, TWIST_FRAMES
from raptor_ik.kinematics import rotation_zyx, twist_to_base

#: Largest |x|, |y|, |z| of a camera pose [m] (a camera on the vehicle, not beyond it).
MAX_CAMERA_OFFSET = 10.0


@dataclass(frozen=True)
class CameraFrame:
    """The camera's frame name and its pose in raptor_base (xyz [m], rpy [rad])."""

    name: str
    xyz: tuple[float, float, float]
    rpy: tuple[float, float, float]

    @property
    def rotation(self) -> np.ndarray:
        """R (3x3) of the camera's axes in raptor_base."""
        return rotation_zyx(np.array(self.rpy, dtype=float))


def camera_problem(name: str, pose: Sequence[float]) -> str | None:
    """Why a camera frame name and pose [x, y, z, roll, pitch, yaw] are refused, or None."""
    if not name or name in TWIST_FRAMES or any(c.isspace() for c in name):
        return (
            f'camera_frame: {name!r} must be a name other '
            f'than {", ".join(TWIST_FRAMES)}, without spaces'
        )
    if len(pose) != 6 or not all(math.isfinite(v) for v in pose):
        return (
            f'camera_pose: expected 6 finite numbers [x, y, z, roll, pitch, yaw], got {list(pose)}'
        )
    if (
        max(abs(v) for v in pose[:3]) > MAX_CAMERA_OFFSET
        or max(abs(v) for v in pose[3:]) > 2.0 * math.pi
    ):
        return (
            f'camera_pose: position within +-{MAX_CAMERA_OFFSET} m and angles within +-2 pi rad, '
            f'got {list(pose)}'
        )
    return None


def twist_for_ik(twist: np.ndarray, frame: str, camera: CameraFrame) -> tuple[np.ndarray, str]:
    """(twist, frame) as RateIK takes it.

    a camera twist rotated into raptor_base; ValueError for a frame that is none of raptor_base,
    raptor_tool and the camera's.
    """
    if frame == camera.name:
        return twist_to_base(np.asarray(twist, dtype=float), camera.rotation), BASE_FRAME
    if frame not in TWIST_FRAMES:
        raise ValueError(
            f'unknown frame {frame!r} (known: {", ".join((*TWIST_FRAMES, camera.name))})'
        )
    return twist, frame
