"""Which topics a tapping node takes (mcap_record, live_view): `topics` minus `exclude_topics`.

Both parameters are lists of topic names, relative ones resolved in the node's namespace;
`topics` unset takes every topic. Pure: the nodes pass their parameters and namespace in.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Iterable

from raptor_description.ros.params import ParamSpec, UNSET_STRINGS


def resolve(name: str, namespace: str) -> str:
    """Return the absolute topic name of `name` in `namespace`.

    ('twist_cmd', '/raptor') -> '/raptor/twist_cmd'.
    """
    if name.startswith('/'):
        return name
    return f'{namespace.rstrip("/")}/{name}'


def resolve_all(names: Iterable[str] | None, namespace: str) -> set[str] | None:
    """Return the absolute names of `names` (empty names left out); None when unset."""
    return None if names is None else {resolve(n, namespace) for n in names if n}


def selection_specs(done: str) -> tuple[ParamSpec, ParamSpec]:
    """Return the `topics` and `exclude_topics` parameters of a node whose topics are `done`.

    `done`: what the node does with a topic, as a past participle ('recorded').
    """
    return (
        ParamSpec(
            'topics',
            UNSET_STRINGS,
            f'Topics {done} (relative names resolve in the node namespace); unset: all.',
            read_only=True,
        ),
        ParamSpec('exclude_topics', UNSET_STRINGS, f'Topics never {done}.', read_only=True),
    )


@dataclass(frozen=True)
class TopicSelection:
    """The absolute names wanted (None: every topic) and those excluded."""

    wanted: frozenset[str] | None = None
    excluded: frozenset[str] = field(default_factory=frozenset)

    @classmethod
    def of(
        cls, topics: Iterable[str] | None, exclude: Iterable[str] | None, namespace: str
    ) -> TopicSelection:
        """Return the selection that a node's `topics` and `exclude_topics` parameters give."""
        wanted = resolve_all(topics, namespace)
        return cls(
            None if wanted is None else frozenset(wanted),
            frozenset(resolve_all(exclude, namespace) or ()),
        )

    def admits(self, topic: str) -> bool:
        """Whether `topic` (an absolute name) is taken."""
        return (self.wanted is None or topic in self.wanted) and topic not in self.excluded
