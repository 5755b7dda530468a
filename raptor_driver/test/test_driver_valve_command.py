"""Raw valve commands over the link (valve_command / valve_telemetry).

The driver core's valve frames and the emulator's hydraulic arm, frame by frame between the two
cores: the arm follows the raw demands, the pressures come back, a demand beyond +-1 is refused
at both ends, a stale valve_cmd closes the valves, and one source drives the arm at a time.
"""

import numpy as np

from raptor_driver.codec import FrameCodec, StreamDecoder
from raptor_driver.driver_config import check_timing, DriverConfig
from raptor_driver.driver_core import DriverCore
from raptor_driver.emulator_core import ArmEmulatorCore
from raptor_driver.frame_spec import load_frame_spec
from raptor_dynamics.hydraulic_arm import HydraulicArm
from raptor_dynamics.hydraulic_params import load_hydraulic_arm
from raptor_dynamics.model import RaptorModel

CODEC = FrameCodec(load_frame_spec())
MODEL = RaptorModel.default()
CFG = DriverConfig(cycle_period=0.01, response_timeout=0.007, command_timeout=0.1)


class Pair:
    def __init__(self):
        self.driver = DriverCore(CODEC, CFG)
        self.plant = HydraulicArm(MODEL, load_hydraulic_arm(MODEL.cfg))
        self.arm = ArmEmulatorCore(CODEC, self.plant, hold_timeout=0.05)
        self.t = 0.0
        self.sent, self.telemetry = [], []

    def cycle(self):
        frame = self.driver.poll(self.t)
        self.sent.append(CODEC.decode(frame).message)
        for r in self.arm.receive(frame, self.t + 0.001):
            self.telemetry += self.driver.receive(r.data, self.t + 0.002)
        self.driver.update(self.t + 0.009)
        self.t += 0.01

    def run(self, seconds, valve=None):
        for _ in range(int(round(seconds / 0.01))):
            if valve is not None:
                assert self.driver.set_valve(valve, self.t) is None
            self.cycle()


def test_the_arm_follows_raw_valve_commands_and_sends_its_pressures():
    assert check_timing(CFG, CODEC, 115200) is None
    pair = Pair()
    pair.run(0.05)
    assert pair.driver.request_arm(True, pair.t)[0]
    q0 = pair.plant.q
    u = np.zeros(6)
    u[1] = 0.18  # about 0.3 rad/s
    pair.run(0.5, valve=u)
    assert pair.sent[-1] == 'valve_command'
    moved = pair.plant.q - q0
    assert moved[1] > 0.05 and np.all(np.abs(np.delete(moved, 1)) < 5e-3), moved
    tel = pair.telemetry[-1]
    assert tel.pressures is not None and len(tel.pressures) == 12
    assert np.allclose(tel.pressures, pair.plant.pressures.ravel(), atol=2e3)  # 1 kPa steps
    assert pair.arm.counters.valve_commands >= 49
    # stale: heartbeats, the arm holds with its valves closed
    pair.run(0.3)
    assert pair.sent[-1] == 'heartbeat' and pair.arm.holding
    q_hold = pair.plant.q
    pair.run(0.5)
    assert np.max(np.abs(pair.plant.q - q_hold)) < 1e-3


def test_valve_commands_beyond_range_or_beside_effort_are_refused():
    pair = Pair()
    pair.run(0.05)
    pair.driver.request_arm(True, pair.t)
    for bad in ([0.0] * 5, [1.2, 0, 0, 0, 0, 0], [float('nan')] + [0.0] * 5):
        assert pair.driver.set_valve(bad, pair.t) is not None
    assert pair.driver.counters.valves_refused == 3
    assert pair.driver.set_effort([0.0] * 6, pair.t) is None
    assert 'effort' in pair.driver.set_valve([0.1] + [0.0] * 5, pair.t)
    # a frame whose demand is beyond +-1 (int16 -32768) is refused by the arm as every command out
    # of its range: not applied, the answer (valve_telemetry) carries the fault flag
    frame = CODEC.encode_raw(
        'valve_command', {'valve': (-32768, 0, 0, 0, 0, 0), 'jaw_rate': 0}, 1, 1
    )
    (reply,) = pair.arm.receive(frame, pair.t)
    assert pair.arm.counters.refused == 1 and pair.arm.counters.valve_commands == 0
    assert 'beyond +-1' in pair.arm.last_refusal and pair.arm.holding
    (answer,) = StreamDecoder(CODEC).feed(reply.data)
    assert answer.message == 'valve_telemetry' and 'fault' in CODEC.value(answer, 'status')
