"""DiscreteSMC on the hydraulic valves (the tracking scenario's hydraulic runs): their cost."""

import numpy as np
import pytest

from raptor_control.law import make_law
from raptor_control.scenarios import metrics, run_sampled
from raptor_control.tracking_scenario import make_plant
from raptor_control.trajectory import MinimumJerkMove, Q_FINAL
from raptor_description.config import load_config
from raptor_dynamics.hydraulics import load_hydraulics, valve_aware_config
from raptor_dynamics.model import RaptorModel


@pytest.fixture(scope='module')
def worst_rms():
    truth = RaptorModel.default()
    desired = MinimumJerkMove(truth.q_init, Q_FINAL, 4.0)
    aware = valve_aware_config(load_config(), load_hydraulics(load_config()))
    out = {}
    for name, actuator, model in (
        ('ideal', 'ideal', RaptorModel.default()),
        ('hydraulic', 'hydraulic', RaptorModel.default()),
        ('aware', 'hydraulic', RaptorModel.from_config(aware)),
    ):
        plant = make_plant(truth, actuator)
        run = run_sampled(make_law('discrete', model, 0.01), plant, desired, 5.0, 0.01)
        assert run.t[-1] == pytest.approx(4.99)  # ran to the end (no divergence stop)
        out[name] = max(metrics(run)['rms_error_rad'])
    return out


def test_valves_unknown_to_the_controller_cost_tracking(worst_rms):
    # The flow-pressure slope (tau_relief / v_max, 20-45x the modelled friction) is unmodelled
    # damping.
    assert worst_rms['hydraulic'] > 10.0 * worst_rms['ideal']


def test_valve_slope_in_the_controller_model_recovers_most_of_it(worst_rms):
    assert worst_rms['aware'] < 0.2 * worst_rms['hydraulic']
    assert worst_rms['aware'] > worst_rms['ideal']  # dead band and spool lag stay unmodelled
    assert np.isfinite(worst_rms['aware'])
