"""Whether dls_ik yields to pose_mover, from pose_mover's state messages (pure core; times in s).

pose_mover's `~/state`: 'stopping before NAME' -> dls_ik ignores twists and ramps the arm down
(it still sends setpoints); 'moving to NAME' -> dls_ik sends nothing (pose_mover does); anything
else (idle, aborted) -> teleop. A yielding state not heard again within `timeout` (pose_mover
re-sends it every 0.5 s) is taken as pose_mover lost: teleop again, counted.
"""

from __future__ import annotations

import math

TELEOP = 'teleop'
STOPPING = 'stopping'
YIELD = 'yield'


class PoseMoverGate:
    """The mode dls_ik is in, and when it must resync to the measured joints (on leaving YIELD)."""

    def __init__(self, timeout: float = 1.5) -> None:
        self.timeout = timeout
        self.state = ''
        self._heard = -math.inf
        self.lost = 0
        self._was = TELEOP

    def on_state(self, state: str, now: float) -> None:
        """pose_mover's state received at now."""
        self.state, self._heard = state, now

    def _mode(self, now: float) -> str:
        if self.state.startswith('moving to'):
            mode = YIELD
        elif self.state.startswith('stopping before'):
            mode = STOPPING
        else:
            return TELEOP
        if now - self._heard > self.timeout:
            self.lost += 1
            self.state = f'lost: pose_mover silent for {self.timeout:g} s during {self.state}'
            return TELEOP
        return mode

    def update(self, now: float) -> tuple[str, bool]:
        """(mode at now, whether dls_ik takes the arm back from pose_mover now: resync then)."""
        mode = self._mode(now)
        resumed = self._was == YIELD and mode != YIELD
        self._was = mode
        return mode, resumed
