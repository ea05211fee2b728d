"""Sub-problems: same domain and objects, a given state as init, a subgoal as goal."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import pytest

from nsplan.model import Literal, Plan, State, Task, atom, validate
from nsplan.planners import (
    BreadthFirstSearch,
    Budget,
    FastDownward,
    GreedyBestFirstSearch,
    Planner,
    PlanResult,
    Status,
    make_subtask,
    solve_subproblem,
)
from planners.planner_support import shared_task


@dataclass
class RecordingPlanner:
    """A planner that records the tasks it is given and solves them with BFS."""

    name: str = "recording"
    seen: list[Task] = field(default_factory=list)

    def solve(self, task: Task, budget: Budget) -> PlanResult:
        self.seen.append(task)
        return BreadthFirstSearch().solve(task, budget)


def midway_state(task: Task, steps: int) -> State:
    """Return the state after the first ``steps`` steps of a shortest plan."""
    plan = BreadthFirstSearch().solve(task, Budget(10.0)).plan
    assert plan is not None
    state = task.init
    for step in list(plan)[:steps]:
        state = task.ground(step.name, step.args).apply(state)
    return state


SUBGOAL = (Literal(atom("on", "c", "b")), Literal(atom("holding", "d"), positive=False))


def test_subtask_keeps_domain_and_objects() -> None:
    """The sub-task shares domain and objects, with the state as init and subgoal as goal."""
    task = shared_task("blocksworld", "p01.pddl")
    state = midway_state(task, 2)
    sub = make_subtask(task, state, SUBGOAL)
    assert sub.domain_pddl == task.domain_pddl and sub.objects == task.objects
    assert sub.init == state and sub.goal == SUBGOAL


@pytest.mark.parametrize("planner_factory", [BreadthFirstSearch, GreedyBestFirstSearch, "fd"])
def test_subproblem_plan_reaches_subgoal_from_state(
    planner_factory: Callable[[], Planner] | str, request: pytest.FixtureRequest
) -> None:
    """Every planner's sub-plan is valid from the given state and reaches the subgoal."""
    task = shared_task("blocksworld", "p01.pddl")
    planner: Planner
    if isinstance(planner_factory, str):
        make_fd: Callable[..., FastDownward] = request.getfixturevalue("make_fd")
        planner = make_fd("lama-first")
    else:
        planner = planner_factory()
    state = midway_state(task, 2)
    result = solve_subproblem(planner, task, state, SUBGOAL, Budget(20.0))
    assert result.solved and result.plan is not None
    assert validate(make_subtask(task, state, SUBGOAL), result.plan).valid
    assert result.stats["planner_calls"] == 1
    assert 0 <= result.stats["subproblem_build_s"] <= result.wall_time_s


def test_subgoal_that_already_holds_needs_no_planner_call() -> None:
    """A subgoal true in the state gets the empty plan without calling the planner."""
    task = shared_task("blocksworld", "p01.pddl")
    planner = RecordingPlanner()
    held = next(iter(task.init))
    result = solve_subproblem(planner, task, task.init, [Literal(held)], Budget(5.0))
    assert result.status is Status.SOLVED_OPTIMAL and result.plan == Plan()
    assert planner.seen == [] and result.stats["planner_calls"] == 0


def test_unsolvable_subgoal_is_reported_unsolvable() -> None:
    """A contradictory subgoal is proven unsolvable, not mistaken for a timeout."""
    task = shared_task("blocksworld", "p01.pddl")
    cycle = [Literal(atom("on", "a", "b")), Literal(atom("on", "b", "a"))]
    result = solve_subproblem(RecordingPlanner(), task, task.init, cycle, Budget(10.0))
    assert result.status is Status.UNSOLVABLE
