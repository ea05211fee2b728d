"""``auto``: pick the subgoal planner per sub-problem from a cheap complexity estimate.

The paper (IV-A) suggests estimating a sub-problem's size "by empirically measuring the
planning time spent by ... a symbolic planner for a sampled P_i" and sending big ones to
the MCTS LLM planner. We read the estimate as a *short symbolic probe*: the in-process
search runs with a small cap on stored states. A sub-problem it solves within the cap is
small, and its plan is used as it is (no process start, no second search). One it cannot
is large and goes to the next planner in ``chain`` (Fast Downward by default; the MCTS
planner can be placed there once it exists). The relaxed-plan length at the sub-problem's
start is recorded too, as the number a reader can compare across sub-problems.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import replace
from typing import TYPE_CHECKING

from nsplan.errors import ConfigError
from nsplan.planners.base import Budget, PlanResult, Status
from nsplan.planners.search import WeightedAStar

if TYPE_CHECKING:
    from nsplan.model import Task
    from nsplan.planners import Planner

__all__ = ["AutoPlanner"]


class AutoPlanner:
    """Probe with a capped in-process search; hand what it cannot solve to ``chain``."""

    def __init__(
        self,
        chain: Sequence[Planner],
        *,
        probe_states: int = 3000,
        probe_weight: float = float("inf"),
        improve_states: int = 0,
        improve_max_length: int = 10,
        clock: Callable[[], float] = time.perf_counter,
    ) -> None:
        if not chain:
            raise ConfigError(
                "auto needs at least one planner for sub-problems the probe cannot solve"
            )
        self._probe = WeightedAStar(weight=probe_weight, max_states=probe_states, clock=clock)
        self._chain = tuple(chain)
        self._improve = (
            WeightedAStar(weight=1.0, max_states=improve_states, clock=clock)
            if improve_states > 0
            else None
        )
        self._improve_max_length = improve_max_length
        self._clock = clock

    @property
    def name(self) -> str:
        """Return the record name."""
        return "auto"

    def solve(self, task: Task, budget: Budget) -> PlanResult:
        """Return the probe's plan if it finds one, else the first chained planner's result.

        The result is the chosen planner's, typed fields included (its failure stage and
        reason, its own fallback, its model usage), under the name ``auto``.
        """
        start = self._clock()
        probe = self._probe.solve(task, budget)
        details: dict[str, object] = {
            "probe": {"status": probe.status.value, "states": probe.stats.get("states", 0)},
        }
        # A probe's "unsolvable" is a proof (the goal is unreachable even ignoring deletes, or
        # the reachable space ran dry), so no other planner is asked.
        if probe.solved and self._improve is not None and probe.plan is not None:
            if 1 < len(probe.plan) <= self._improve_max_length:
                better = self._improve.solve(task, budget)
                details["improve"] = {
                    "status": better.status.value,
                    "length": len(better.plan) if better.plan is not None else None,
                }
                if better.plan is not None and len(better.plan) < len(probe.plan):
                    probe = replace(better, wall_time_s=self._clock() - start)
        if probe.solved or probe.status is Status.UNSOLVABLE:
            details["chosen"] = probe.planner
            return replace(
                probe, planner=self.name, config=f"probe:{probe.config}", details=details
            )
        result = probe
        for planner in self._chain:
            left = None if budget.time_s is None else budget.time_s - (self._clock() - start)
            if left is not None and left <= 0:
                break
            result = planner.solve(task, Budget(time_s=left, memory_mb=budget.memory_mb))
            details["chosen"] = planner.name
            if result.solved or result.status is Status.UNSOLVABLE:
                break
        return replace(
            result,
            planner=self.name,
            config=f"{details.get('chosen', probe.planner)}:{result.config}",
            wall_time_s=self._clock() - start,
            details=details,
        )
