"""The pure-Python reference planners: one behaviour suite over both, plus each one's own."""

from __future__ import annotations

import itertools

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from nsplan.errors import ConfigError
from nsplan.model import Task, validate
from nsplan.pddl import load_task
from nsplan.planners import (
    BitsetTask,
    BreadthFirstSearch,
    Budget,
    FFHeuristic,
    GreedyBestFirstSearch,
    Status,
)
from planners.planner_support import DATA, SMALL, blocks_task, blocksworld_task, shared_task

SEARCHES = [BreadthFirstSearch, GreedyBestFirstSearch]
SOLVED = {
    BreadthFirstSearch: Status.SOLVED_OPTIMAL,
    GreedyBestFirstSearch: Status.SOLVED_SATISFICING,
}


def fake_clock(step: float) -> itertools.count[float]:
    return itertools.count(0.0, step)


@pytest.mark.parametrize("search", SEARCHES, ids=lambda c: c.name)
@pytest.mark.parametrize("folder, problem", SMALL, ids=[f"{d}/{p}" for d, p in SMALL])
def test_plans_are_valid(search: type, folder: str, problem: str) -> None:
    """Both searches solve the small fixtures with plans the validator accepts."""
    task = shared_task(folder, problem)
    result = search().solve(task, Budget(30.0))
    assert result.status is SOLVED[search]
    assert result.plan is not None
    report = validate(task, result.plan)
    assert report.valid, report.describe()
    assert result.cost == report.cost
    assert result.stats["expanded"] >= 1 and result.stats["generated"] >= 1


@pytest.mark.parametrize("search", SEARCHES, ids=lambda c: c.name)
@pytest.mark.parametrize("problem", ["unsolvable-cycle.pddl", "unsolvable-unreachable.pddl"])
def test_exhausted_state_space_is_proven_unsolvable(search: type, problem: str) -> None:
    """Running out of reachable states proves that no plan exists."""
    result = search().solve(blocks_task(problem), Budget(30.0))
    assert result.status is Status.UNSOLVABLE
    assert result.plan is None


@pytest.mark.parametrize("search", SEARCHES, ids=lambda c: c.name)
def test_budget_is_checked_against_the_injected_clock(search: type) -> None:
    """With a clock that jumps a second per reading, a 5 s budget stops after a few steps."""
    clock = fake_clock(1.0)
    result = search(clock=lambda: next(clock)).solve(
        blocks_task("blocks-14-hard.pddl"), Budget(5.0)
    )
    assert result.status is Status.TIMEOUT
    assert result.stats["expanded"] <= 5


@pytest.mark.parametrize("search", SEARCHES, ids=lambda c: c.name)
def test_state_cap_reports_out_of_memory(search: type) -> None:
    """The in-process memory guard caps stored states and says so."""
    result = search(max_states=50).solve(blocks_task("blocks-14-hard.pddl"), Budget(30.0))
    assert result.status is Status.OUT_OF_MEMORY
    assert "50" in result.message


@pytest.mark.parametrize("search", SEARCHES, ids=lambda c: c.name)
def test_goal_true_initially_gives_empty_plan(search: type) -> None:
    """A task whose goal holds at the start is solved by the empty plan."""
    task = shared_task("blocksworld", "p01.pddl")
    task = task.with_problem(goal=[])
    result = search().solve(task, Budget(5.0))
    assert result.solved and result.plan is not None and len(result.plan) == 0


def test_bad_state_cap_is_config_error() -> None:
    """A non-positive state cap is rejected."""
    with pytest.raises(ConfigError):
        BreadthFirstSearch(max_states=0)


def test_breadth_first_is_shortest_not_cheapest_with_costs() -> None:
    """With action costs, breadth-first search finds the shortest plan and does not claim
    it is optimal; the cost reported is the real one."""
    task = load_task(DATA / "roads-domain.pddl", DATA / "roads-p01.pddl")
    result = BreadthFirstSearch().solve(task, Budget(5.0))
    assert result.status is Status.SOLVED_SATISFICING
    assert result.plan is not None and len(result.plan) == 1 and result.cost == 10.0


def test_ff_heuristic_values() -> None:
    """h is 0 in goal states, infinite where the goal is relaxed-unreachable, and never 0
    in a non-goal state along a plan."""
    task = shared_task("blocksworld", "p01.pddl")
    bt = BitsetTask(task)
    h = FFHeuristic(bt)
    result = BreadthFirstSearch().solve(task, Budget(10.0))
    assert result.plan is not None
    state = task.init
    for step in result.plan:
        assert h(bt.mask(state)) >= 1
        state = task.ground(step.name, step.args).apply(state)
    assert task.is_goal(state) and h(bt.mask(state)) == 0
    stuck = BitsetTask(blocks_task("unsolvable-unreachable.pddl"))
    assert FFHeuristic(stuck)(stuck.init) == float("inf")


@settings(max_examples=25, deadline=None)
@given(n=st.integers(min_value=2, max_value=5), seed=st.integers(min_value=0, max_value=10**6))
def test_random_blocksworld_both_valid_and_greedy_never_shorter(n: int, seed: int) -> None:
    """On random blocksworld tasks both plans are valid, and greedy's is never shorter."""
    task: Task = blocksworld_task(n, seed)
    bfs = BreadthFirstSearch().solve(task, Budget(30.0))
    gbfs = GreedyBestFirstSearch().solve(task, Budget(30.0))
    assert bfs.plan is not None and gbfs.plan is not None
    assert validate(task, bfs.plan).valid and validate(task, gbfs.plan).valid
    assert len(gbfs.plan) >= len(bfs.plan)
