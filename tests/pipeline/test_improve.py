"""Anytime plan improvement: never longer, always valid, detours removed, budgets kept."""

from __future__ import annotations

import itertools
import random
from collections.abc import Callable
from pathlib import Path

import pytest

from nsplan.domains import get_domain
from nsplan.errors import ConfigError
from nsplan.model import Plan, PlanStep, Task, read_plan, validate
from nsplan.pddl import load_task
from nsplan.pipeline import make_method
from nsplan.pipeline.improve import PlanImprover, improvement_time
from nsplan.pipeline.methods import PAPER_SYMBOLIC, resolve_method
from nsplan.planners import Budget
from nsplan.planners.search import BreadthFirstSearch
from pipeline_support import generated

DERIVED = Path(__file__).parent.parent / "data" / "derived" / "blocksworld"
PAPER_DOMAINS = ("blocksworld-new", "gripper-new", "barman-new")


def _witness(domain: str, n: int, index: int = 0) -> tuple[Task, Plan]:
    """Return a generated task and its generator's witness plan (valid, seldom shortest)."""
    task = generated(domain, n, seed=5, index=index)
    problem = get_domain(domain).generate(n, 5, index)
    plan = Plan.of(get_domain(domain).witness(problem))
    assert validate(task, plan).valid
    return task, plan


def _padded(task: Task, plan: Plan, detours: int, rng: random.Random) -> Plan:
    """Insert ``detours`` pairs (an action, then one that undoes it) at random places."""
    steps = list(plan.steps)
    for _ in range(detours):
        at = rng.randrange(len(steps) + 1)
        state = task.init
        for s in steps[:at]:
            state = task.ground(s.name, s.args).apply(state)
        pairs = [
            (a, b)
            for a in task.ground_all()
            if a.applicable(state)
            for b in task.ground_all()
            if b.applicable(a.apply_unchecked(state))
            and b.apply_unchecked(a.apply_unchecked(state)) == state
        ]
        assert pairs, "every paper domain has reversible actions"
        a, b = pairs[rng.randrange(len(pairs))]
        steps[at:at] = [PlanStep(a.name, a.args), PlanStep(b.name, b.args)]
    padded = Plan(tuple(steps))
    assert validate(task, padded).valid
    return padded


@pytest.mark.parametrize(
    "domain,n,index",
    [
        (d, n, i)
        for d in PAPER_DOMAINS
        for n in (2, 3)
        for i in (0, 1)
        if d != "barman-new" or n == 2
    ],
)
def test_improvement_removes_detours_and_keeps_the_plan_valid(
    domain: str, n: int, index: int
) -> None:
    """Padded with detours, a plan comes back valid and no longer than before the padding.

    Elimination is off, so the windows alone must remove the detours.
    """
    task, plan = _witness(domain, n, index)
    padded = _padded(task, plan, 3, random.Random(index + 10 * n))
    result = PlanImprover(30.0, eliminate=False, window_limit=8).improve(task, padded)
    assert validate(task, result.plan).valid
    assert len(result.plan) <= len(plan) < len(padded)
    assert result.stopped == "converged"
    assert all(r.kind == "window" for r in result.rewrites)
    saved = sum(r.old_length - r.new_length for r in result.rewrites)
    assert saved == result.improved_steps == len(padded) - len(result.plan)


def test_an_optimal_plan_is_left_alone() -> None:
    """No window of a shortest plan has a shorter replacement: the input object comes back."""
    task = generated("gripper-new", 2, seed=5)
    found = BreadthFirstSearch().solve(task, Budget(time_s=60)).plan
    assert found is not None
    plan = found
    result = PlanImprover(30.0).improve(task, plan)
    assert result.plan is plan
    assert result.stopped == "converged" and result.rewrites == ()
    assert result.searches > 0


def test_a_zero_budget_returns_the_input_unchanged() -> None:
    """Budget 0 is off: the same object, no search."""
    task, witness = _witness("blocksworld-new", 3)
    plan = _padded(task, witness, 2, random.Random(1))
    for improver, time_s in ((PlanImprover(0.0), None), (PlanImprover(5.0), 0.0)):
        result = improver.improve(task, plan, time_s)
        assert result.plan is plan and result.stopped == "off" and result.searches == 0


def test_a_tiny_budget_stops_on_time() -> None:
    """A clock that runs fast ends the improvement early, with a valid, no longer plan."""
    task, plan = _witness("barman-new", 2)
    padded = _padded(task, plan, 4, random.Random(2))
    ticks = itertools.count()
    improver = PlanImprover(0.02, clock=lambda: next(ticks) * 0.001, eliminate=False)
    result = improver.improve(task, padded)
    assert result.stopped == "time"
    assert len(result.plan) <= len(padded) and validate(task, result.plan).valid
    assert result.searches < 20


def test_the_record_lists_each_improvement() -> None:
    """Each rewrite says where, how long before and after, and when; the record is JSON-able."""
    task, plan = _witness("blocksworld-new", 3)
    padded = _padded(task, plan, 2, random.Random(3))
    record = PlanImprover(30.0, eliminate=False).improve(task, padded).to_record()
    assert record["input_length"] == len(padded)
    assert record["improved_steps"] == len(padded) - record["plan_length"] >= 4
    assert record["rewrites"] and all(
        r["kind"] == "window" and r["new_length"] < r["old_length"] and r["time_s"] >= 0
        for r in record["rewrites"]
    )


def test_an_unsupported_task_is_returned_unchanged_with_the_reason() -> None:
    """Derived predicates are outside what the bitset search expresses exactly."""
    task = load_task(DERIVED / "domain.pddl", DERIVED / "p01.pddl")
    plan = read_plan(DERIVED / "p01.plan")
    result = PlanImprover(5.0).improve(task, plan)
    assert result.plan is plan
    assert result.stopped == "unsupported: derived predicates"


def test_the_allowance_is_the_cap_a_share_of_the_limit_and_what_is_left() -> None:
    """The improvement never takes more than its cap, its share or the time left."""
    assert improvement_time(2.0, 0.1, None, None) == 2.0
    assert improvement_time(2.0, 0.1, 10.0, 9.0) == 1.0
    assert improvement_time(2.0, 0.1, 100.0, 0.5) == pytest.approx(0.45)
    assert improvement_time(2.0, 0.1, 100.0, 0.01) == 0.0


def test_the_pipeline_records_the_improvement() -> None:
    """reoptimize-time on symbolic: stats and trace say what improved; 0 records none."""
    task = generated("gripper-new", 4, seed=5)
    on = make_method("symbolic:decomposer=agenda,reoptimize-time=5").solve(task, Budget(60))
    off = make_method("symbolic:decomposer=agenda,reoptimize-time=0").solve(task, Budget(60))
    assert on.plan is not None and off.plan is not None
    assert validate(task, on.plan).valid and len(on.plan) <= len(off.plan)
    record = on.details["trace"]["improvement"]
    assert record["input_length"] == len(off.plan)
    assert on.stats["improved_steps"] == len(off.plan) - len(on.plan)
    assert 0 < on.stats["time_improvement_s"] <= 5.5
    assert off.details["trace"]["improvement"] is None and off.stats["improved_steps"] == 0


def test_the_paper_configuration_does_not_improve() -> None:
    """PAPER_SYMBOLIC keeps its joined plan; the parameter is checked like any other."""
    assert resolve_method(PAPER_SYMBOLIC).params["reoptimize_time"] == 0.0
    assert resolve_method("auto:reoptimize-time=1.5").params["reoptimize_time"] == 1.5
    with pytest.raises(ConfigError):
        resolve_method("symbolic:reoptimize-time=-1")


_COSTS_DOMAIN = """(define (domain roads)
  (:requirements :strips :typing :action-costs)
  (:types place)
  (:predicates (at ?p - place) (road ?a ?b - place))
  (:functions (total-cost) - number)
  (:action drive :parameters (?a ?b - place)
   :precondition (and (at ?a) (road ?a ?b))
   :effect (and (not (at ?a)) (at ?b) (increase (total-cost) 1)))
  (:action fly :parameters (?a ?b - place)
   :precondition (at ?a)
   :effect (and (not (at ?a)) (at ?b) (increase (total-cost) 100))))"""

_COSTS_PROBLEM = """(define (problem trip) (:domain roads)
  (:objects a b c - place)
  (:init (at a) (road a b) (road b c) (= (total-cost) 0))
  (:goal (at c))
  (:metric minimize (total-cost)))"""


def test_with_action_costs_a_window_is_replaced_only_by_a_cheaper_path() -> None:
    """Flying a -> c is shorter than driving a -> b -> c but dearer: kept; drive+fly is not."""
    from nsplan.pddl import parse_task

    task = parse_task(_COSTS_DOMAIN, _COSTS_PROBLEM)
    driven = Plan.of(["(drive a b)", "(drive b c)"])
    kept = PlanImprover(5.0).improve(task, driven)
    assert kept.plan is driven and kept.stopped == "converged"
    mixed = Plan.of(["(drive a b)", "(fly b c)"])
    better = PlanImprover(5.0).improve(task, mixed)
    assert validate(task, better.plan).valid
    assert validate(task, better.plan).cost < validate(task, mixed).cost


def test_the_pipeline_keeps_the_improvement_within_the_time_limit() -> None:
    """A large reoptimize-time is cut to a tenth of the run's limit."""
    task = generated("barman-new", 3, seed=5)
    planner = make_method("symbolic:decomposer=agenda,reoptimize-time=100")
    result = planner.solve(task, Budget(time_s=5.0))
    assert result.plan is not None and validate(task, result.plan).valid
    assert result.details["trace"]["improvement"]["stopped"] == "time"
    assert result.stats["time_improvement_s"] <= 0.5 + 0.05


def test_elimination_stops_at_the_deadline_with_a_valid_plan(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """Greedy elimination asks before each step: it overran the improver's deadline by its
    whole quadratic pass (about 0.1 s on a Barman-new plan) before it could be stopped."""
    from nsplan.pipeline import eliminate_actions

    task, witness = _witness("blocksworld-new", 3)
    padded = _padded(task, witness, 3, random.Random(4))
    asked = itertools.count()
    assert eliminate_actions(task, padded, should_stop=lambda: True) == padded
    shortened = eliminate_actions(task, padded, should_stop=lambda: next(asked) >= 2)
    assert validate(task, shortened).valid and len(shortened) <= len(padded)
    assert next(asked) == 3, "asked once per step tried, and not after it said stop"
    assert len(eliminate_actions(task, padded)) < len(padded)
    # The improver hands it its own deadline: its stop signal is the improver's clock.
    import nsplan.pipeline.improve as improve

    given: list[Callable[[], bool] | None] = []

    def spy(
        task: Task, plan: Plan, max_length: int = 400, should_stop: Callable[[], bool] | None = None
    ) -> Plan:
        given.append(should_stop)
        return eliminate_actions(task, plan, max_length, should_stop)

    now = [0.0]
    monkeypatch.setattr(improve, "eliminate_actions", spy)
    PlanImprover(5.0, clock=lambda: now[0], max_window=2, min_window=2).improve(task, padded)
    stop = given[0]
    assert stop is not None and not stop()
    now[0] = 10.0  # past the improver's 5 s deadline
    assert stop()
