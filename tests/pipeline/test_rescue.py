"""The dead-end rescue: a decomposition never loses a problem the undivided planner solves.

A one-way domain: from ``s`` the robot may go to ``f`` (where the flag is) and on to ``g``,
or to ``t`` and on to ``g``; no way back. Subgoal 1, "be at t", is reachable, but from ``t``
the flag is lost for good, so the final goal (at g, flag) is a dead end there.
"""

from __future__ import annotations

import pytest

from nsplan.decomposition import Decomposition
from nsplan.model import Literal, validate
from nsplan.pddl import parse_task
from nsplan.pipeline import NeuroSymbolicPlanner, make_method
from nsplan.planners import Budget
from nsplan.planners.search import WeightedAStar

DOMAIN = """
(define (domain oneway)
  (:requirements :strips :typing)
  (:types place)
  (:predicates (at ?p - place) (link ?a ?b - place) (flag-at ?p - place) (flag))
  (:action move :parameters (?a ?b - place)
    :precondition (and (at ?a) (link ?a ?b))
    :effect (and (at ?b) (not (at ?a))))
  (:action grab :parameters (?p - place)
    :precondition (and (at ?p) (flag-at ?p))
    :effect (flag)))
"""
PROBLEM = """
(define (problem p) (:domain oneway)
  (:objects s f t g - place)
  (:init (at s) (link s f) (link f g) (link s t) (link t g) (flag-at f))
  (:goal (and (at g) (flag))))
"""


class _IntoTheDeadEnd:
    """A decomposer whose first subgoal leads into the dead end: be at t."""

    name = "into-the-dead-end"

    def decompose(self, task, state, goal, budget):  # type: ignore[no-untyped-def]
        return Decomposition(((Literal(("at", ("t",))),), tuple(goal)), {"decomposer": self.name})


def _planner(*, rescue: bool, backtracks: int = 0) -> NeuroSymbolicPlanner:
    return NeuroSymbolicPlanner(
        _IntoTheDeadEnd(),
        WeightedAStar(weight=float("inf")),
        max_depth=0,
        backtracks=backtracks,
        rescue=rescue,
        eliminate=False,
    )


def test_without_the_rescue_the_dead_end_loses_the_problem() -> None:
    """Backtracking off and no rescue (the paper has neither): the run fails, as before."""
    task = parse_task(DOMAIN, PROBLEM)
    result = _planner(rescue=False).solve(task, Budget(time_s=10))
    assert result.plan is None and result.failure_stage == "planning"
    assert result.stats["rescues"] == 0


def test_the_rescue_plans_the_goal_undivided_from_the_last_state_that_is_no_dead_end() -> None:
    """The sub-plan into t is undone (t is a dead end for the goal even ignoring deletes)
    and the whole goal is planned from s: a valid plan through f, one rescue recorded."""
    task = parse_task(DOMAIN, PROBLEM)
    result = _planner(rescue=True).solve(task, Budget(time_s=10))
    assert result.plan is not None and validate(task, result.plan).valid
    assert [str(s) for s in result.plan] == ["(move s f)", "(grab f)", "(move f g)"]
    assert result.stats["rescues"] == 1
    records = result.details["trace"]["subgoals"]
    rescued = [r for r in records if "rescue" in r]
    assert len(rescued) == 1 and "after 0 sub-plan(s)" in rescued[0]["rescue"]
    assert rescued[0]["action"] == "planned"


def test_the_rescue_is_nsplans_option_and_off_in_the_papers_configurations() -> None:
    """``rescue`` and ``backtracks`` are named parameters: on for symbolic and auto, off for
    the MCTS methods (the paper's defaults) and in ``PAPER_SYMBOLIC``."""
    from nsplan.pipeline.methods import PAPER_SYMBOLIC, resolve_method

    assert resolve_method("symbolic").params["rescue"] is True
    assert resolve_method("auto").params["rescue"] is True
    assert resolve_method("mcts").params["rescue"] is False
    assert resolve_method("mcts-nodecomp").params["rescue"] is False
    assert resolve_method(PAPER_SYMBOLIC).params["rescue"] is False
    # Backtracking out of a dead end is nsplan's too: the paper's configurations have none.
    assert resolve_method("symbolic").params["backtracks"] == 3
    assert resolve_method("mcts").params["backtracks"] == 0
    assert resolve_method(PAPER_SYMBOLIC).params["backtracks"] == 0


@pytest.mark.slow
def test_barman_new_seed_9191_is_no_longer_lost_to_a_dead_end() -> None:
    """The problem issue 21 names: the agenda's sub-plans led into a dead end (shaker state)
    that the three backtracks did not undo; whole-problem lama-first solves it. The rescue
    then planned it undivided. Since the greedy search boosts helpful actions its sub-plans
    no longer enter that dead end, so it is solved with the rescue and without (the rescue
    itself is tested on the one-way domain above: 80 seeds of Barman-new n = 10, 9180-9259,
    gave no dead end to test it on)."""
    from nsplan.domains import get_domain

    dom = get_domain("barman-new")
    task = parse_task(dom.domain_pddl, dom.generate(10, 9191, 0).problem_pddl)
    for spec in ("symbolic:decomposer=agenda", "symbolic:decomposer=agenda,rescue=false"):
        result = make_method(spec).solve(task, Budget(time_s=120))
        assert result.plan is not None and validate(task, result.plan).valid, spec
