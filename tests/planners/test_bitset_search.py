"""The in-process search: valid plans, proofs of unsolvability, limits, determinism."""

from __future__ import annotations

import time
from pathlib import Path

import pytest

from nsplan.model import Literal, validate
from nsplan.pddl import load_task
from nsplan.planners import BreadthFirstSearch, Budget, Status
from nsplan.planners.bitset import BitsetTask
from nsplan.planners.search import GREEDY, Ordering, WeightedAStar, best_first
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


def test_boosting_the_helpful_list_shortens_barman_cocktail_plans() -> None:
    """GREEDY boosts the helpful list after progress, as lama-first does: shorter plans here.

    On Barman-new n = 6 (seed 11) each single-cocktail sub-problem takes 10-11 steps with
    the boost and 12 without; every plan stays valid.
    """
    task = generated("barman-new", 6)
    plain = Ordering(0.0, 1.0, lazy=True, preferred=True)
    assert GREEDY.boost > 0 and plain.boost == 0
    totals = []
    for order in (GREEDY, plain):
        total = 0
        for lit in task.goal:
            sub = task.with_problem(goal=(lit,))
            status, plan, _ = best_first(
                BitsetTask(sub),
                order,
                deadline=float("inf"),
                clock=time.perf_counter,
                max_states=5000,
                stats={},
            )
            assert plan is not None and validate(sub, plan).valid, status
            total += len(plan)
        totals.append(total)
    assert totals[0] < totals[1]
