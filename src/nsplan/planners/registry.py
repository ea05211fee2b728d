"""The planner registry: an explicit map from name to factory, no discovery magic."""

from __future__ import annotations

import inspect
from collections.abc import Callable
from typing import Any

from nsplan.errors import ConfigError
from nsplan.planners.base import Planner
from nsplan.planners.fast_downward import FastDownward
from nsplan.planners.search import BreadthFirstSearch, GreedyBestFirstSearch

#: Name -> factory; the factory's keyword arguments are the planner's options. ``bfs`` and
#: ``gbfs`` are orderings of the one in-process loop (``nsplan.planners.search``); ``gbfs``
#: is the lazy greedy search the pipeline runs as ``WeightedAStar(weight=inf)``, on any task.
PLANNERS: dict[str, Callable[..., Planner]] = {
    "fd": FastDownward,
    "bfs": BreadthFirstSearch,
    "gbfs": GreedyBestFirstSearch,
}


def make_planner(name: str, **options: Any) -> Planner:
    """Build the planner registered as ``name`` with ``options``.

    Unknown names and options raise ``ConfigError`` (bad user input), checked against the
    factory's signature so that a ``TypeError`` from inside a constructor is not mistaken
    for a bad option.
    """
    factory = PLANNERS.get(name)
    if factory is None:
        raise ConfigError(f"unknown planner {name!r}; known: {', '.join(sorted(PLANNERS))}")
    try:
        inspect.signature(factory).bind(**options)
    except TypeError as exc:
        raise ConfigError(f"bad options for planner {name!r}: {exc}") from None
    return factory(**options)
