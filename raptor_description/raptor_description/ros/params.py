"""A node parameter's declaration: `ParamSpec` (default, description, range, check; pure).

`ros.node.Params` declares a list of them on a node; `param_docs` derives the defaults files and
README tables from the same lists. A value a node refuses at start is a `ParameterError`: one line
with the parameter, the value and what is allowed.
"""

from __future__ import annotations

from dataclasses import dataclass
import math
from typing import Any, Callable, Iterable

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor

from raptor_description.settings import settings_of


@dataclass(frozen=True)
class Unset:
    """The default of a parameter declared without a value: its type alone.

    `type_name` is the rclpy `Parameter.Type` member the node declares it with; `kind` says it
    in words.
    """

    type_name: str
    kind: str


#: A list of strings, unset unless given (rclpy's Parameter.Type.STRING_ARRAY).
UNSET_STRINGS = Unset('STRING_ARRAY', 'a list of strings')


@dataclass(frozen=True)
class ParamSpec:
    """A node parameter: default, description, optional range/choices/check.

    `check(value) -> str | None` returns a reason when the value is refused.
    Sequences must keep the default's length when `fixed_length` is set.
    """

    name: str
    default: Any
    description: str
    min: float | None = None
    max: float | None = None
    choices: tuple[Any, ...] | None = None
    check: Callable[[Any], str | None] | None = None
    fixed_length: bool = True
    read_only: bool = False

    def declared_default(self, parameter_types: Any) -> Any:
        """Return the default as a node declares it: an `Unset`'s type from `parameter_types`.

        `parameter_types`: rclpy's `Parameter.Type` (this module does not import rclpy).
        """
        if isinstance(self.default, Unset):
            return parameter_types[self.default.type_name]
        return self.default

    def descriptor(self) -> ParameterDescriptor:
        """Return the rclpy descriptor (with range constraints where they apply)."""
        text = self.description
        if self.choices:
            text += f' One of: {", ".join(map(str, self.choices))}.'
        d = ParameterDescriptor(description=text, read_only=self.read_only)
        if isinstance(self.default, bool) or (self.min is None and self.max is None):
            return d
        lo = self.min if self.min is not None else -math.inf
        hi = self.max if self.max is not None else math.inf
        if isinstance(self.default, int):
            d.integer_range = [
                IntegerRange(
                    from_value=int(max(lo, -(2**62))), to_value=int(min(hi, 2**62)), step=0
                )
            ]
        elif isinstance(self.default, float):
            d.floating_point_range = [
                FloatingPointRange(from_value=float(lo), to_value=float(hi), step=0.0)
            ]
        return d

    def validate(self, value: Any) -> str | None:
        """Reason the value is refused, or None when it is acceptable."""
        reason = self.shape_problem(value) or self.bounds_problem(value)
        if reason:
            return reason
        return self.check(value) if self.check else None

    def shape_problem(self, value: Any) -> str | None:
        """Reason the value has the wrong length or a non-finite number, or None."""
        items = value if isinstance(value, (list, tuple)) else [value]
        if (
            isinstance(self.default, (list, tuple))
            and self.fixed_length
            and len(items) != len(self.default)
        ):
            return f'{self.name}: expected {len(self.default)} values, got {len(items)}'
        for v in items:
            if isinstance(v, float) and not math.isfinite(v):
                return f'{self.name}: {v} is not finite'
        return None

    def bounds_problem(self, value: Any) -> str | None:
        """Reason the value is outside the range or the choices (what `allowed()` says)."""
        items = value if isinstance(value, (list, tuple)) else [value]
        for v in items:
            if isinstance(v, (int, float)) and not isinstance(v, bool):
                if self.min is not None and v < self.min:
                    return f'{self.name}: {v} is below the minimum {self.min}'
                if self.max is not None and v > self.max:
                    return f'{self.name}: {v} is above the maximum {self.max}'
        if self.choices is not None and value not in self.choices:
            return f'{self.name}: {value!r} is not one of {self.choices}'
        return None

    def allowed(self) -> str:
        """Say in words which values this parameter takes (type, range, choices, length)."""
        if self.choices is not None:
            return 'one of ' + ', '.join(map(str, self.choices))
        kind = _kind(self.default)
        if isinstance(self.default, (list, tuple)):
            items = _PLURAL.get(_kind(self.default[0]), 'values') if self.default else 'values'
            count = f'{len(self.default)} ' if self.fixed_length else ''
            kind = f'a list of {count}{items}'
        if self.min is not None and self.max is not None:
            return f'{kind} in [{self.min}, {self.max}]'
        if self.min is not None:
            return f'{kind} >= {self.min}'
        if self.max is not None:
            return f'{kind} <= {self.max}'
        return kind


_PLURAL = {'an integer': 'integers', 'a number': 'numbers', 'a string': 'strings'}


def _kind(value: Any) -> str:
    if isinstance(value, Unset):
        return value.kind
    if isinstance(value, bool):
        return 'true or false'
    if isinstance(value, int):
        return 'an integer'
    if isinstance(value, float):
        return 'a number'
    if isinstance(value, str):
        return 'a string'
    return type(value).__name__


class ParameterError(ValueError):
    """A parameter value a node refuses at start: the parameter, the value and what is allowed."""

    def __init__(self, spec: ParamSpec | None, value: Any, reason: str = '') -> None:
        """`reason`: what `spec.allowed()` does not already say (a check's, a type's), or ''."""
        self.spec, self.value, self.reason = spec, value, reason
        if spec is None:
            text = f'parameters refused together: {reason}'
        else:
            because = f' ({reason.removeprefix(spec.name + ": ")})' if reason else ''
            text = f'parameter {spec.name}: {value!r} refused{because}; allowed: {spec.allowed()}'
        super().__init__(text)


def loop_rate_line(rate_hz: float, parameter: str) -> str:
    """Return a loop node's start-up line: the loop rate [Hz] it assumes, from `parameter`."""
    return (
        f'loop rate: {rate_hz:g} Hz (parameter {parameter}; the scripted graphs set every loop '
        "node's from raptor_bringup_scripts/config/graph.yaml)"
    )


#: What a loop-rate parameter's description ends with (`loop_rate_spec`).
GRAPH_RATE_NOTE = 'One loop rate for the whole graph: config/graph.yaml in the scripts.'


def loop_rate_spec(name: str, description: str, max_rate: float = 2000.0) -> ParamSpec:
    """Return a loop node's rate parameter `name` [Hz]: default 100, read-only (set at start).

    A loop rate is graph-wide (graph_config checks that the nodes agree at start): changed on
    one running node, it would no longer agree with the others'.
    """
    return ParamSpec(
        name,
        100.0,
        f'{description} {GRAPH_RATE_NOTE}',
        min=1.0,
        max=max_rate,
        read_only=True,
    )


def setting_specs(
    config: Any, names: Iterable[str], prefix: str = '', read_only: Iterable[str] = ()
) -> tuple[ParamSpec, ...]:
    """Return the ParamSpecs of a config's settings (`settings.setting`): default from `config`.

    Each parameter is named `prefix` + the field's name; the fields named in `read_only` are
    set at start only.
    """
    fixed = set(read_only)
    known = settings_of(config)
    return tuple(
        ParamSpec(
            prefix + n,
            getattr(config, n),
            known[n].description,
            known[n].min,
            known[n].max,
            known[n].choices,
            read_only=n in fixed,
        )
        for n in names
    )
