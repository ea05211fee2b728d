"""Sub-problems: the task's domain and objects, a given state as init, a subgoal as goal.

The subgoal planner calls this once per subgoal, so what it adds to the planner's own time
is paid many times per task: building the sub-task is a shallow copy (``Task.with_problem``
shares the domain and the single-action groundings), and a subgoal that already holds
costs no planner call at all.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterable
from dataclasses import replace
from typing import TYPE_CHECKING

from nsplan.model import Literal, Plan, holds_all
from nsplan.planners.base import Budget, Planner, PlanResult, Status

if TYPE_CHECKING:
    from nsplan.model import Atom, Task


def make_subtask(
    task: Task, state: Iterable[Atom], goal: Iterable[Literal], name: str | None = None
) -> Task:
    """Return ``task`` with ``state`` as its initial state and ``goal`` as its goal."""
    return task.with_problem(init=state, goal=goal, name=name or f"{task.name}-sub")


def solve_subproblem(
    planner: Planner,
    task: Task,
    state: Iterable[Atom],
    goal: Iterable[Literal],
    budget: Budget,
    *,
    clock: Callable[[], float] = time.perf_counter,
) -> PlanResult:
    """Solve the sub-problem from ``state`` to the conjunction ``goal`` with ``planner``.

    ``stats["subproblem_build_s"]`` records the time spent building the sub-task, and
    ``wall_time_s`` includes it. If the subgoal already holds in ``state`` the result is an
    empty, optimal plan and the planner is not called (``stats["planner_calls"]`` is 0).
    """
    start = clock()
    state = frozenset(state)
    literals = tuple(goal)
    if holds_all(literals, state):
        return PlanResult(
            Status.SOLVED_OPTIMAL,
            plan=Plan(),
            cost=0.0,
            wall_time_s=clock() - start,
            planner_time_s=0.0,
            stats={"subproblem_build_s": 0.0, "planner_calls": 0},
            planner=planner.name,
            message="the subgoal already holds",
        )
    subtask = make_subtask(task, state, literals)
    built = clock() - start
    result = planner.solve(subtask, budget)
    return replace(
        result,
        wall_time_s=result.wall_time_s + built,
        stats={**result.stats, "subproblem_build_s": built, "planner_calls": 1},
    )
