"""An excitation profile as the trajectory_msgs/JointTrajectory excitation_player sends (pure).

Used by excitation_player_node and by `raptor_excitation`, which checks the same message as
trajectory_controller would.
"""

from __future__ import annotations

from builtin_interfaces.msg import Duration
import numpy as np
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from raptor_description.config import load_config
from raptor_description.ros.stamps import from_ns
from raptor_dynamics.excitation import ExcitationProfile

NAMES = list(load_config().joints.names)


def trajectory_message(
    profile: ExcitationProfile, point_period: float, stamp_ns: int = 0
) -> JointTrajectory:
    """Return the profile as one JointTrajectory: a point every `point_period` s.

    At rest at the end; stamp_ns: the header stamp [ns] (0: start on receipt).
    """
    k1 = int(np.ceil(profile.duration / point_period))
    msg = JointTrajectory(joint_names=NAMES)
    msg.header.stamp.sec, msg.header.stamp.nanosec = from_ns(stamp_ns)
    for k in range(k1 + 1):
        tk = min(k * point_period, profile.duration)
        q, qd, qdd = profile(tk)
        ns = int(round(tk * 1e9))
        msg.points.append(
            JointTrajectoryPoint(
                positions=q.tolist(),
                velocities=qd.tolist(),
                accelerations=qdd.tolist(),
                time_from_start=Duration(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000),
            )
        )
    return msg
