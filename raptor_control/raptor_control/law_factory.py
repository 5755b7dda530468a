"""`LawConfig` and `make_law`: one of the two control laws from its settings (pure core).

`LawConfig`'s fields are the smc_controller node's law parameters (`ros.params.setting_specs`):
default, unit, range and description are written here once, and `make_law` refuses the values
the node refuses.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from raptor_control.discrete_smc import (
    design_gains,
    DiscreteSMC,
    MAX_REACHING_PER_PERIOD,
    REACHING_PER_PERIOD,
)
from raptor_control.thesis_smc import ThesisSMC
from raptor_description.settings import check_settings, setting
from raptor_dynamics.model import RaptorModel

LAWS = ('discrete', 'thesis')


@dataclass(frozen=True)
class LawConfig:
    """The law, its period and the discrete law's design settings (`discrete_smc.design_gains`).

    ValueError naming the first setting outside its range.
    """

    law: str = setting(
        'discrete',
        "Control law: 'discrete' (sampled-loop design) or 'thesis' "
        '(continuous-time law of the thesis: diverges when sampled).',
        choices=LAWS,
    )
    control_period: float = setting(
        0.01,
        'Design period of the discrete law and nominal sample period [s]. One loop rate for the '
        'whole graph: config/graph.yaml in the scripts.',
        min=1e-4,
        max=0.05,
    )
    reaching_per_period: float = setting(
        REACHING_PER_PERIOD,
        'Discrete law: reaching-loop pole per period, (lam_z + k/phi) dt.',
        min=0.01,
        max=MAX_REACHING_PER_PERIOD,
    )
    loop_delay: float = setting(
        0.0,
        'Discrete law: loop delay the gains tolerate (state -> torque applied) [s]; '
        'caps the reaching rate at 0.5 / loop_delay. 0: no cap. In the scripts: '
        'config/graph.yaml.',
        min=0.0,
        max=1.0,
    )
    k_switch: float = setting(
        5.0,
        'Discrete law: switching amplitude [rad/s^2] (times the sampled inertia).',
        min=1e-3,
        max=1e3,
    )
    integral_limit: float = setting(
        0.05,
        'Discrete law: bound of the error integral per joint [rad s].',
        min=1e-6,
        max=10.0,
    )

    def __post_init__(self) -> None:
        check_settings(self)


def make_law(
    law: str, model: RaptorModel, control_period: float, effort_limit=None, **settings: Any
) -> ThesisSMC | DiscreteSMC:
    """Build `law` ('thesis' or 'discrete') for `model` at `control_period` [s].

    `settings`: the other `LawConfig` fields (k_switch, integral_limit, reaching_per_period,
    loop_delay); `effort_limit` [N m] per joint. ValueError for a setting out of its range.
    """
    return law_from(LawConfig(law, control_period, **settings), model, effort_limit)


def law_from(config: LawConfig, model: RaptorModel, effort_limit=None) -> ThesisSMC | DiscreteSMC:
    """Build the law of `config` for `model`; `effort_limit` [N m] per joint.

    None: the discrete law the model's limits, the thesis law unlimited.
    """
    if config.law == 'thesis':
        return ThesisSMC(model, effort_limit=effort_limit)
    gains = design_gains(
        config.control_period,
        k=config.k_switch,
        integral_limit=config.integral_limit,
        per_period=config.reaching_per_period,
        loop_delay=config.loop_delay,
    )
    return DiscreteSMC(model, config.control_period, gains, effort_limit=effort_limit)
