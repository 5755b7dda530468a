"""Node `actuator_player`: the actuator identification experiments on `valve_cmd`.

The profile `actuator_identification` of sim.sh / hil.sh. Once `valve_cmd` has
`wait_for_subscribers` subscribers and a first `joint_states` has arrived, it waits `start_delay`
s (valves centred), checks the plan (every pose and window inside the joint limits and
`keep_out_margin` m clear of the keep-out volumes, the move from where the arm is too), then runs
raptor_control.actuator_experiments' program: every joint state is answered with one valve
command (so lock-step runs through it), and each experiment's start is published on
`actuator_experiment` (std_msgs/String, JSON: kind, joint, pose, command, speed, t = the state's
stamp) for raptor_identify --actuators. It drives the arm only where nothing else does: it does
not start, or aborts, while effort_cmd, joint_setpoint or joint_trajectory has a publisher (a
controller, trajectory_controller). The deadman (`deadman_button` of `joy`, the pilot taking
the arm) aborts it: valves centred from then on. Logs 'profile actuator_identification
started', then 'profile actuator_identification finished' or '... aborted: why' (the graph
scripts time and judge a run by these lines); after the end the valves stay centred.
"""

from __future__ import annotations

import json

import numpy as np
from rclpy.node import Node
from sensor_msgs.msg import JointState, Joy
from std_msgs.msg import Float64MultiArray, String

from raptor_control.actuator_experiments import ExperimentConfig, ExperimentProgram
from raptor_description.config import load_config
from raptor_description.joint_order import joint_vector
from raptor_description.ros.node import (
    DiagnosticsPublisher,
    ERROR,
    OK,
    Params,
    ParamSpec,
    run_node,
)
from raptor_dynamics.actuator_run import SEGMENT_TOPIC, VALVE_TOPIC
from raptor_dynamics.hydraulic_params import hydraulic_arm_file_problem, load_hydraulic_arm

_CFG = load_config()
NAMES = list(_CFG.joints.names)
#: Topics whose publisher drives the arm another way: the experiments neither start nor go on
#: while one of them has a publisher (the profile runs with no controller).
OTHER_COMMANDS = ('effort_cmd', 'joint_setpoint', 'joint_trajectory')
_DEFAULT = ExperimentConfig(
    poses=((0.0, 0.5, -0.9, 0.5, 0.0, 0.0), (0.0, 0.0, 0.6, -0.5, -1.2, 0.0))
)


def _poses_problem(value) -> str | None:
    if len(value) == 0 or len(value) % 6:
        return 'poses: 6 joint angles [rad] per pose, one pose after the other'
    return None


def _joints_problem(value) -> str | None:
    if not value or any(not 1 <= j <= 6 for j in value):
        return 'joints: joint numbers 1..6'
    return None


SPECS = [
    ParamSpec('hydraulics_file', '', "The arm's hydraulics as the team knows them (the position "
              "loop's valve model); '' = the packaged config/hydraulics.yaml.",
              check=hydraulic_arm_file_problem, read_only=True),
    ParamSpec('poses', [float(x) for p in _DEFAULT.poses for x in p],
              'The poses [rad], 6 angles each, one after the other.', check=_poses_problem,
              fixed_length=False, read_only=True),
    ParamSpec('joints', [1, 2, 3, 4, 5, 6], 'The joints to test (1..6), in order.',
              check=_joints_problem, fixed_length=False, read_only=True),
    ParamSpec('window', _DEFAULT.window, "Tested joint's travel around its pose [rad].",
              min=0.05, max=1.0, read_only=True),
    ParamSpec('flow_commands', list(_DEFAULT.flow_commands),
              'Flow map: the valve command magnitudes, each both ways.', fixed_length=False,
              read_only=True),
    ParamSpec('step_time', _DEFAULT.step_time, 'Longest flow-map step [s].', min=0.2, max=30.0,
              read_only=True),
    ParamSpec('creep_time', _DEFAULT.creep_time, 'Creep test at each pose [s].', min=1.0,
              max=600.0, read_only=True),
    ParamSpec('chirp_time', _DEFAULT.chirp_time, 'PRBS on the slow ramp [s].', min=0.5,
              max=60.0, read_only=True),
    ParamSpec('sweep_speeds', list(_DEFAULT.sweep_speeds), 'Seal-friction sweeps [rad/s].',
              fixed_length=False, read_only=True),
    ParamSpec('sweep_range', _DEFAULT.sweep_range, 'Sweep half-range [rad].', min=0.02,
              max=0.9, read_only=True),
    ParamSpec('validation_time', _DEFAULT.validation_time, 'Held-out segment per joint [s].',
              min=0.5, max=60.0, read_only=True),
    ParamSpec('keep_out_file', '', "Keep-out volumes YAML; '' = raptor_description's.",
              read_only=True),
    ParamSpec('keep_out_margin', 0.05, 'Least clearance of every planned pose and window [m].',
              min=0.0, max=1.0, read_only=True),
    ParamSpec('deadman_button', 4, "joy's deadman (joy_to_twist's enable_button): pressed = "
              'abort.', min=0, max=63, read_only=True),
    ParamSpec('start_delay', 1.0, 'Wait this long [s] after the first joint state.', min=0.0,
              max=3600.0, read_only=True),
    ParamSpec('wait_for_subscribers', 1, 'Wait until valve_cmd has this many subscribers.',
              min=0, max=100, read_only=True),
]  # fmt: skip


def experiment_config(p: Params) -> ExperimentConfig:
    """Return the program's settings from the node's parameters."""
    poses = np.reshape(np.array(p.poses, float), (-1, 6))
    return ExperimentConfig(
        poses=tuple(tuple(x) for x in poses), joints=tuple(int(j) - 1 for j in p.joints),
        window=p.window, flow_commands=tuple(p.flow_commands), step_time=p.step_time,
        creep_time=p.creep_time, chirp_time=p.chirp_time, sweep_speeds=tuple(p.sweep_speeds),
        sweep_range=p.sweep_range, validation_time=p.validation_time,
    )  # fmt: skip


class ActuatorPlayer(Node):
    def __init__(self) -> None:
        super().__init__('actuator_player')
        self.params = p = Params(self, SPECS)
        from raptor_dynamics.model import RaptorModel
        from raptor_ik.keep_out import KeepOut, load_keep_out

        model = RaptorModel.from_config(_CFG)
        self.keep_out = KeepOut(model, load_keep_out(p.keep_out_file or None))
        prior = load_hydraulic_arm(_CFG, p.hydraulics_file or None)
        self.program = ExperimentProgram(
            experiment_config(p),
            prior,
            model.lower,
            model.upper,
            model.viscous_friction,
            model.velocity_limit,
        )
        self.program.check_plan(self._clearance, p.keep_out_margin)
        self._valve_pub = self.create_publisher(Float64MultiArray, VALVE_TOPIC, 10)
        self._label_pub = self.create_publisher(String, SEGMENT_TOPIC, 100)
        self.create_subscription(JointState, 'joint_states', self._on_state, 100)
        self.create_subscription(Joy, 'joy', self._on_joy, 10)
        self._state, self._ready = 'waiting', None
        self._diag = DiagnosticsPublisher(self)
        self.create_timer(1.0, self._report)

    def _clearance(self, q: np.ndarray) -> float:
        return float(self.keep_out.distances(q).min()) if self.keep_out.pairs else float('inf')

    def _on_joy(self, msg: Joy) -> None:
        b = self.params.deadman_button
        if self._state == 'running' and len(msg.buttons) > b and msg.buttons[b] == 1:
            self._end('aborted: the deadman was pressed (the pilot takes the arm)')

    def _on_state(self, msg: JointState) -> None:
        try:
            q = joint_vector(NAMES, msg.name, msg.position, 'position')
        except ValueError:
            return
        t = msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9
        u = np.zeros(6)
        if self._state == 'waiting':
            if self._valve_pub.get_subscription_count() >= self.params.wait_for_subscribers:
                self._ready = t if self._ready is None else self._ready
                if t - self._ready >= self.params.start_delay:
                    self._start(t, q)
        if self._state == 'running' and (other := self._other_command()):
            self._end(f'aborted: {other} has a publisher (something else drives the arm)')
        if self._state == 'running':
            cmd = self.program.command(t, q)
            if cmd.started is not None:
                self._label_pub.publish(String(data=cmd.started.to_json(t)))
            u = cmd.u
            if cmd.finished:
                self._end('finished')
        self._valve_pub.publish(Float64MultiArray(data=u.tolist()))

    def _other_command(self) -> str | None:
        """Return the first of OTHER_COMMANDS that has a publisher, or None."""
        return next((c for c in OTHER_COMMANDS if self.count_publishers(c)), None)

    def _start(self, t: float, q: np.ndarray) -> None:
        other = self._other_command()
        if other:
            self._state = 'refused'
            self.get_logger().error(
                f'profile actuator_identification aborted: {other} has a publisher (something '
                'else drives the arm; the experiments run with no controller)'
            )
            return
        problem = self.program.start_problem(q, self._clearance, self.params.keep_out_margin)
        if problem:
            self._state = 'refused'
            self.get_logger().error(f'profile actuator_identification aborted: {problem}')
            return
        self._state = 'running'
        self.get_logger().info(
            f'profile actuator_identification started: about {self.program.duration_estimate:.0f}'
            f' s ({len(self.program.poses)} poses, joints {list(self.params.joints)})'
        )

    def _end(self, how: str) -> None:
        if how != 'finished':
            self.program.abort(how)
        self._state = 'finished' if how == 'finished' else 'aborted'
        log = self.get_logger().info if how == 'finished' else self.get_logger().error
        log(f'profile actuator_identification {how}')

    def _report(self) -> None:
        seg = self.program.segment
        level = ERROR if self._state in ('aborted', 'refused') else OK
        values = {'state': self._state, 'segment': json.dumps(seg.__dict__) if seg else ''}
        self._diag.publish(level, self.program.aborted or self._state, values)


def main(args: list[str] | None = None) -> None:
    run_node(ActuatorPlayer, args)
