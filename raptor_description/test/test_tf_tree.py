"""The transform tree: link transforms compose to the DH chain; joint order by name; rate gate."""

import numpy as np
import pytest

from raptor_description.config import load_config
from raptor_description.dh import dh_fk
from raptor_description.tf_tree import compose, link_transforms, RateGate


def test_link_transforms_compose_to_dh_fk():
    cfg = load_config()
    rng = np.random.default_rng(3)
    for _ in range(20):
        q = rng.uniform(-2.0, 2.0, 6)
        frames = link_transforms(cfg, q)
        assert [f.child for f in frames] == [
            *(f'raptor_link{i}' for i in range(1, 7)),
            'raptor_tool',
        ]
        assert frames[0].parent == 'raptor_base'
        np.testing.assert_allclose(compose(frames), dh_fk(cfg, q), atol=1e-12)
    with pytest.raises(ValueError):
        link_transforms(cfg, np.array([0.0, np.nan, 0, 0, 0, 0]))


def test_rate_gate_passes_one_event_per_period_and_restarts_on_a_step_back():
    gate = RateGate(0.02)  # 50 Hz
    stamps = [k * 2_000_000 for k in range(100)]  # 500 Hz for 0.2 s
    passed = [t for t in stamps if gate.due(t)]
    assert passed == stamps[::10]
    assert gate.due(0)  # a replayed or restarted source
    assert [t for t in (5, 6, 7) if RateGate(0.0).due(t)] == [5, 6, 7]
    with pytest.raises(ValueError, match='period'):
        RateGate(float('nan'))
