"""Node parameters: `ParamSpec` (default, description, range, check) and `Params`.

`Params` validates the values as a whole.
"""

from __future__ import annotations

from dataclasses import dataclass
import math
from typing import Any, Callable, Iterable, Mapping, Sequence

from rcl_interfaces.msg import (
    FloatingPointRange,
    IntegerRange,
    ParameterDescriptor,
    SetParametersResult,
)
import rclpy
from rclpy.node import Node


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
            if isinstance(v, (int, float)) and not isinstance(v, bool):
                if self.min is not None and v < self.min:
                    return f'{self.name}: {v} is below the minimum {self.min}'
                if self.max is not None and v > self.max:
                    return f'{self.name}: {v} is above the maximum {self.max}'
        if self.choices is not None and value not in self.choices:
            return f'{self.name}: {value!r} is not one of {self.choices}'
        return self.check(value) if self.check else None


class Params:
    """Declared, validated parameters of a node, read as attributes or by name.

    A set request is validated as a whole against every spec and the optional
    `cross_check(values) -> reason | None`; a refused request changes nothing.
    After an accepted change `on_change(names)` is called.
    """

    def __init__(
        self,
        node: Node,
        specs: Sequence[ParamSpec],
        cross_check: Callable[[Mapping[str, Any]], str | None] | None = None,
        on_change: Callable[[set[str]], None] | None = None,
    ) -> None:
        self._specs = {s.name: s for s in specs}
        self._cross_check = cross_check
        self._on_change = on_change
        self._values: dict[str, Any] = {}
        for s in specs:
            value = node.declare_parameter(s.name, s.default, s.descriptor()).value
            reason = s.validate(value)
            if reason:
                raise ValueError(f'parameter {reason}')
            self._values[s.name] = value
        reason = cross_check(self._values) if cross_check else None
        if reason:
            raise ValueError(f'parameters: {reason}')
        node.add_on_set_parameters_callback(self._on_set)

    def __getattr__(self, name: str) -> Any:
        try:
            return self.__dict__['_values'][name]
        except KeyError as exc:
            raise AttributeError(name) from exc

    def __getitem__(self, name: str) -> Any:
        return self._values[name]

    def as_dict(self) -> dict[str, Any]:
        """Return a copy of the current values."""
        return dict(self._values)

    def _on_set(self, params: Iterable[rclpy.parameter.Parameter]) -> SetParametersResult:
        new = dict(self._values)
        changed: set[str] = set()
        for p in params:
            spec = self._specs.get(p.name)
            if spec is None:
                continue
            reason = spec.validate(p.value)
            if reason:
                return SetParametersResult(successful=False, reason=reason)
            new[p.name] = p.value
            changed.add(p.name)
        reason = self._cross_check(new) if self._cross_check else None
        if reason:
            return SetParametersResult(successful=False, reason=reason)
        self._values = new
        if changed and self._on_change:
            self._on_change(changed)
        return SetParametersResult(successful=True)
