"""The in-process search: valid plans, proofs of unsolvability, limits, determinism."""

from __future__ import annotations

from pathlib import Path

import pytest

from nsplan.model import Literal, validate
from nsplan.pddl import load_task
from nsplan.planners import BreadthFirstSearch, Budget, Status
from nsplan.planners.search import WeightedAStar
from pipeline_support import generated

IPC = Path(__file__).parent.parent / "data" / "ipc"


@pytest.mark.parametrize("weight", [1.0, float("inf")])
@pytest.mark.parametrize("domain", ["blocksworld-new", "gripper-new"])
def test_plans_are_valid_and_close_to_shortest(domain: str, weight: float) -> None:
    """Both modes return valid plans; A* (w = 1) is within 1.2 times breadth-first's length."""
    task = generated(domain, 3)
    result = WeightedAStar(weight=weight).solve(task, Budget(30))
    assert result.plan is not None and validate(task, result.plan).valid
    if weight == 1.0:
        shortest = BreadthFirstSearch().solve(task, Budget(60)).plan
        assert shortest is not None and len(result.plan) <= 1.2 * len(shortest)


def test_unreachable_goal_is_proven_unsolvable() -> None:
    """Holding a block with an empty hand is unreachable: UNSOLVABLE, not a timeout."""
    task = generated("blocksworld-new", 3)
    bad = task.with_problem(goal=(Literal(("holding", ("b1",))), Literal(("hand-empty", ()))))
    for weight in (1.0, float("inf")):
        assert WeightedAStar(weight=weight).solve(bad, Budget(30)).status is Status.UNSOLVABLE


def test_state_limit_is_reported_as_out_of_memory() -> None:
    """A state cap too small for the task ends as OUT_OF_MEMORY with the reason."""
    task = load_task(IPC / "gripper" / "domain.pddl", IPC / "gripper" / "prob02.pddl")
    result = WeightedAStar(weight=float("inf"), max_states=3).solve(task, Budget(30))
    assert result.status is Status.OUT_OF_MEMORY and "state limit" in result.message


def test_same_task_same_plan() -> None:
    """The search is deterministic: the same task gives the same plan."""
    task = generated("gripper-new", 4)
    a = WeightedAStar(weight=float("inf")).solve(task, Budget(30)).plan
    b = WeightedAStar(weight=float("inf")).solve(task, Budget(30)).plan
    assert a == b and a is not None
