"""geometry_msgs vectors as plain numbers (pure; anything with x, y, z)."""

from __future__ import annotations

from typing import Any


def six(first: Any, second: Any) -> list[float]:
    """x, y, z of first, then of second: a twist's linear, angular; a wrench's force, torque."""
    return [first.x, first.y, first.z, second.x, second.y, second.z]
