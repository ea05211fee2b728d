"""Planners on domains with derived predicates: solved and validated, or UNSUPPORTED."""

from __future__ import annotations

from collections.abc import Callable

import pytest

from nsplan.model import Task, validate
from nsplan.pddl import load_task, parse_task
from nsplan.planners import (
    BreadthFirstSearch,
    Budget,
    FastDownward,
    GreedyBestFirstSearch,
    Planner,
    Status,
)
from nsplan.planners.search import WeightedAStar
from support import DATA

DERIVED = DATA / "derived"
CASES = ["blocksworld", "rooms"]
#: Shortest plan lengths. Rooms: the fixture's plan has 7 steps, but walking to r3 and
#: closing both of its doors leaves one room to light (6 steps).
SHORTEST = {"blocksworld": 6, "rooms": 6}


def _task(folder: str) -> Task:
    return load_task(DERIVED / folder / "domain.pddl", DERIVED / folder / "p01.pddl")


@pytest.mark.parametrize("folder", CASES)
@pytest.mark.parametrize(
    ("planner", "status"),
    [
        (BreadthFirstSearch, Status.SOLVED_OPTIMAL),
        (GreedyBestFirstSearch, Status.SOLVED_SATISFICING),
    ],
    ids=["bfs", "gbfs"],
)
def test_search_finds_a_valid_plan(
    planner: Callable[[], Planner], status: Status, folder: str
) -> None:
    """BFS and GBFS judge applicability and goals on derived states: valid plans, BFS's
    shortest (GBFS's h_FF relaxes derived atoms approximately, and still finds one)."""
    task = _task(folder)
    result = planner().solve(task, Budget(60.0))
    assert result.status is status, result.message
    assert result.plan is not None
    report = validate(task, result.plan)
    assert report.valid, report.describe()
    if status is Status.SOLVED_OPTIMAL:
        assert len(result.plan) == SHORTEST[folder]


def test_breadth_first_proves_a_derived_goal_unreachable() -> None:
    """Contradictory derived goals: the reachable state space is exhausted."""
    task = _task("rooms")
    problem = (DERIVED / "rooms" / "p01.pddl").read_text()
    # `danger` (a reachable room is dark) and `safe` (every room is lit or isolated)
    # exclude each other; each alone is reachable.
    goal = "(:goal (and (danger) (safe)))"
    impossible = parse_task(task.domain_pddl, problem[: problem.index("(:goal")] + goal + ")")
    result = BreadthFirstSearch().solve(impossible, Budget(60.0))
    assert result.status is Status.UNSOLVABLE, result.message


def test_bitset_search_refuses_derived_predicates() -> None:
    """The pipeline's bitset search says UNSUPPORTED at once, so callers can fall back."""
    result = WeightedAStar(weight=float("inf")).solve(_task("blocksworld"), Budget(10.0))
    assert result.status is Status.UNSUPPORTED
    assert "derived predicates" in result.message
    assert WeightedAStar().solve(_task("rooms"), Budget(10.0)).status is Status.UNSUPPORTED


@pytest.mark.parametrize("folder", CASES)
def test_lama_first_solves_and_nsplan_accepts_its_plan(
    make_fd: Callable[..., FastDownward], folder: str
) -> None:
    """Fast Downward evaluates the axioms natively; its plan passes nsplan's validator."""
    task = _task(folder)
    result = make_fd("lama-first").solve(task, Budget(60.0))
    assert result.status is Status.SOLVED_SATISFICING, result.message
    assert result.plan is not None
    report = validate(task, result.plan)
    assert report.valid, report.describe()
    assert result.cost == report.cost


_OR_DOMAIN = """(define (domain o) (:requirements :strips :disjunctive-preconditions)
  (:predicates (a) (b) (done))
  (:action go :parameters () :precondition (or (a) (b)) :effect (done)))"""


@pytest.mark.parametrize(
    ("goal", "reason"),
    [("(done)", "non-conjunctive preconditions"), ("(or (a) (done))", "non-conjunctive goals")],
)
def test_bitset_search_refuses_what_its_masks_cannot_test(goal: str, reason: str) -> None:
    """An ``or`` precondition or goal is UNSUPPORTED, not ignored (it returned an invalid
    plan, ``(go)`` with neither ``a`` nor ``b``, and the empty plan for the ``or`` goal)."""
    domain = _OR_DOMAIN if goal == "(done)" else _OR_DOMAIN.replace("(or (a) (b))", "(b)")
    task = parse_task(domain, f"(define (problem p) (:domain o) (:init) (:goal {goal}))")
    for weight in (1.0, float("inf")):
        result = WeightedAStar(weight=weight).solve(task, Budget(10.0))
        assert result.status is Status.UNSUPPORTED, result.plan
        assert reason in result.message
